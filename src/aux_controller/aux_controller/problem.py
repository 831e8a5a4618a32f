"""
The paper's optimal control problem (2)-(3) on model (1): its bounds, result and evaluation.
The evaluation judges a trajectory against it: cost, bound violations, terminal residual.

J is counted in "seconds of full generator power" (u3 = 1 for one second); ``OcpResult.cost_j``
multiplies by the generator's rated electrical power. x1 is coolant minus ambient temperature, so its
bounds are the temperature limits in degC minus the ambient temperature of the horizon. The
formulation and its choices are in doc/controller.md.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from aux_common.signals import ExternalSeries
from aux_common.units import RPM
from aux_controller.model import (clutch_fan_engine_power_w, ClutchFan, cold_friction_power_w, ColdRunning,
                                  ControlModelParams, psi_c, warm_rubbing_power_w)
from aux_controller.settings import ControllerSettings


@dataclasses.dataclass(frozen=True)
class StateBounds:
    x1_min: float   # [K] coolant minus ambient
    x1_max: float
    x2_min: float   # [-]
    x2_max: float

    @property
    def x_mid(self) -> np.ndarray:
        return np.array([(self.x1_min + self.x1_max) / 2, (self.x2_min + self.x2_max) / 2])


def generator_rating(settings: ControllerSettings):
    """
    The electrical variant whose rating curve bounds u3 (aux_common.config), or None without one.
    Read from the variant file as aux_controller.factory.apply_electrical reads it (never from aux_plant).
    """
    name = settings.problem.electrical
    if not name:
        return None
    from aux_common.config import load_electrical_variant
    return load_electrical_variant(name)


def generator_command_max(settings: ControllerSettings, rating, engine_speed_rad_per_s, n: int) -> np.ndarray:
    """
    Largest u3 per stage.
    With a rating curve (``generator_rating``) and a predicted engine speed: the rating at that speed
    over the generator's largest rating (u3 = 1), within [0, 1]; otherwise generator_command_max for
    every stage (an electrical variant's rating at cruise speed).
    """
    p = settings.problem
    if rating is None or engine_speed_rad_per_s is None:
        return np.full(n, p.generator_command_max)
    speed = np.asarray(engine_speed_rad_per_s, dtype=float)[:n]
    return np.clip(rating.available_power_w(speed) / p.generator_max_power_w, 0.0, 1.0)


def pump_floor(settings: ControllerSettings, v1_w) -> np.ndarray:
    """
    Least pump speed per stage [-] for the predicted heat v1 [W]: a floor on the pump, not on u1.

    The larger of the fixed flow floor (pump_floor_min) and the share of the full pump flow that
    carries v1 within the engine's coolant rise limit (v1 / pump_rise_heat_w, off when that is 0),
    at most 1. u1, the radiator flow, may be lower: the bypass takes the rest. The pump's power is
    that of max(u1, floor) (nlp.NlpSolver; doc/controller.md, "The coolant side").
    """
    p = settings.problem
    v1 = np.asarray(v1_w, dtype=float)
    rise = np.maximum(v1, 0.0) / p.pump_rise_heat_w if p.pump_rise_heat_w > 0 else np.zeros(v1.shape)
    return np.minimum(np.maximum(rise, p.pump_floor_min), 1.0)


def has_pump_floor(settings: ControllerSettings) -> bool:
    """Whether the settings give the pump a floor at all (pump_floor_min or pump_rise_heat_w > 0)."""
    return settings.problem.pump_floor_min > 0 or settings.problem.pump_rise_heat_w > 0


def clutch_fan(settings: ControllerSettings) -> ClutchFan | None:
    """The fan on its viscous clutch that model (1) and the cost see, or None for a commanded fan."""
    return None if settings.problem.fan_commanded else ClutchFan()


def clutch_fan_inputs(data: ExternalSeries, n: int) -> np.ndarray:
    """
    Per step [n, 2]: the ambient temperature [degC] and the engine speed [rad/s] the clutch fan sees.
    The predicted engine speed, or the motorway cruise speed (aux_common.config) where none is predicted.
    """
    return np.column_stack([np.full(n, float(data.ambient_degc)), _engine_speed(data, n)])


def clutch_fan_cost(settings: ControllerSettings, cf: ClutchFan, x1, inputs, delta):
    """
    The clutch fan's fuel in the cost's unit (u3 seconds per second, cost (2)) while fuel is injected.
    delta times its engine power as generator output of the same fuel: P_fan,engine eta_gen / P_gen,max
    (the braking power's conversion in aux_controller.nlp); free without fuel, as the other loads.
    ``inputs`` is (ambient [degC], engine speed [rad/s]) as clutch_fan_inputs gives them.
    """
    p = settings.problem
    power_w = clutch_fan_engine_power_w(x1, inputs[0], inputs[1], cf)
    return delta * power_w * p.generator_efficiency / p.generator_max_power_w


def cold_running(settings: ControllerSettings) -> ColdRunning | None:
    """The engine's cold-running friction that the cost sees (setting ``cold_running``), or None."""
    return ColdRunning() if settings.problem.cold_running else None


def _engine_speed(data: ExternalSeries, n: int) -> np.ndarray:
    """[rad/s] the predicted engine speed per step, or the motorway cruise speed where none is predicted."""
    from aux_common.config import CRUISE_ENGINE_SPEED_RPM
    if data.engine_speed_rad_per_s is None:
        return np.full(n, CRUISE_ENGINE_SPEED_RPM * RPM)
    return np.asarray(data.engine_speed_rad_per_s, dtype=float)[:n]


def cold_running_inputs(data: ExternalSeries, n: int, cr: ColdRunning) -> np.ndarray:
    """
    Per step [n, 2]: the ambient temperature [degC] and the warm engine's rubbing friction [W].

    The friction at the predicted engine speed (model.warm_rubbing_power_w; the cruise speed where none is predicted).
    """
    return np.column_stack([np.full(n, float(data.ambient_degc)), warm_rubbing_power_w(_engine_speed(data, n), cr)])


def cold_running_cost(settings: ControllerSettings, cr: ColdRunning, x1, inputs, delta):
    """
    The engine's cold-running friction in the cost's unit (u3 seconds per second, cost (2)) while fuel is injected.
    delta times its crankshaft power as generator output of the same fuel, P_cold eta_gen / P_gen,max (as the
    clutch fan and the braking power); free without fuel, as the other loads and the paper's ledger.
    ``inputs`` is (ambient [degC], warm rubbing friction [W]) as cold_running_inputs gives them.
    """
    p = settings.problem
    return delta * cold_friction_power_w(x1, inputs[0], inputs[1], cr) * p.generator_efficiency \
        / p.generator_max_power_w


def state_bounds(settings: ControllerSettings, ambient_degc: float) -> StateBounds:
    """
    The bounds the plan keeps: the limits tightened by the margins.
    A back-off for the control model's error against the plant; the run summaries judge against the
    limits themselves.
    """
    m1, m2 = settings.problem.coolant_margin_k, settings.problem.soc_margin
    return StateBounds(settings.problem.coolant_min_degc + m1 - ambient_degc,
                       settings.problem.coolant_max_degc - m1 - ambient_degc,
                       settings.problem.soc_min + m2, settings.problem.soc_max - m2)


@dataclasses.dataclass
class OcpResult:
    """Outcome of one solve. On failure ``x``/``u`` hold the best iterate (or the initial guess)."""

    solver: str                 # 'nlp/fatrop', 'nlp/ipopt', 'pmp'
    status: str                 # solver's return status
    success: bool
    iterations: int
    solve_time_s: float         # [s] wall time
    step_s: float
    x: np.ndarray               # [N+1, 2] states
    u: np.ndarray               # [N, 3] inputs
    cost_s: float               # the paper's J: sum h delta u3 [s of full generator power]
    objective: float            # full objective (J + penalties + regularisation)
    violation_s: float          # [s] time with a state bound violated by more than the tolerance
    max_violation: dict         # {'x1_k': .., 'x2': ..} largest bound violations
    terminal_residual: np.ndarray  # x_N - x_mid
    lambda2: float = float('nan')   # pmp: the buffer's adjoint (first segment)
    extra: dict = dataclasses.field(default_factory=dict)

    def cost_j(self, generator_max_power_w: float) -> float:
        """J in joules of generator electrical energy."""
        return self.cost_s * generator_max_power_w


VIOLATION_TOL = {'x1_k': 0.05, 'x2': 1e-4}


def evaluate(x: np.ndarray, u: np.ndarray, data: ExternalSeries, bounds: StateBounds, step_s: float) -> dict:
    """Paper cost, bound violations and terminal residual of a trajectory (states at the grid points)."""
    n = len(data)
    x1v = np.maximum(np.maximum(bounds.x1_min - x[:n, 0], x[:n, 0] - bounds.x1_max), 0.0)
    x2v = np.maximum(np.maximum(bounds.x2_min - x[:n, 1], x[:n, 1] - bounds.x2_max), 0.0)
    violated = (x1v > VIOLATION_TOL['x1_k']) | (x2v > VIOLATION_TOL['x2'])
    return {
        'cost_s': float(step_s * np.sum(data.delta * u[:, 2])),
        'violation_s': float(step_s * np.count_nonzero(violated)),
        'max_violation': {'x1_k': float(x1v.max(initial=0.0)), 'x2': float(x2v.max(initial=0.0))},
        'terminal_residual': x[n] - bounds.x_mid,
    }


def hand_optimum_constant_soc(params: ControlModelParams, u1: float, u2: float, v4_w: float) -> float:
    """u3 that keeps the SOC constant (f2 = 0 <=> psi_n = 0): (c9 v4 + psi_c(u1, u2)) / c8."""
    return (params.c9 * v4_w + psi_c(u1, u2, params)) / params.c8
