"""The receding-horizon optimal controller (section 4.2.1) with its safety fallback.

Every control horizon tc the problem (2)-(3) is solved over the prediction horizon tp from the
measured state with the predicted external variables; the first tc of the plan is applied. A failed
solve, a solve later than the time budget, a missing or stale prediction, or a measured state outside
the model's range switches to the ``rule_based`` controller at once (reported in the status) and the
next successful solve returns to optimal control. Between solves the measured coolant temperature
has the last word near its limits (``CoolantGuard``: a blend towards full or least cooling, engaged at
once, released slowly, and near a limit a rate limit on pump and fan moving towards it).

Interface shared by all controllers: ``reset()``, ``update(t_s, state, prediction) -> ControllerStatus``,
``command_at(t_s, state) -> Command | None``, ``status()``.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Protocol

import numpy as np

from aux_plant.control_model import ControlModelParams, psi_c
from aux_controller.baselines import Command, ControllerStatus, PlantSnapshot, RuleBasedController
from aux_controller.ocp import HorizonData, NlpSolver, OcpResult
from aux_controller.settings import ControllerSettings

# The model's range: outside it the control model is not trusted (estimates).
MODEL_COOLANT_RANGE_DEGC = (0.0, 120.0)


class Controller(Protocol):
    name: str

    def reset(self) -> None: ...

    def update(self, t_s: float, state: PlantSnapshot, prediction) -> ControllerStatus: ...

    def command_at(self, t_s: float, state: PlantSnapshot) -> Command | None: ...

    def status(self) -> ControllerStatus: ...


@dataclasses.dataclass(frozen=True)
class Prediction:
    """Predicted external variables from ``stamp_s`` on the controller grid (aux_msgs/Prediction)."""

    stamp_s: float          # [s] time the prediction starts from
    data: HorizonData       # sample k holds from stamp + k h
    source: str = 'oracle'
    confidence: float = 1.0


@dataclasses.dataclass(frozen=True)
class FaultInjection:
    """For tests: force solves inside [from_s, until_s) to fail, or add a delay to their measured time."""

    kind: str = 'none'      # 'none', 'fail', 'slow'
    from_s: float = 0.0
    until_s: float = math.inf
    delay_s: float = 10.0   # [s] added to the measured solve time for 'slow'

    def __post_init__(self):
        if self.kind not in ('none', 'fail', 'slow'):
            raise ValueError(f"fault kind must be 'none', 'fail' or 'slow', got {self.kind!r}")

    def active(self, t_s: float) -> bool:
        return self.kind != 'none' and self.from_s <= t_s < self.until_s


class OptimalController:
    """Receding-horizon energy-optimal control with the rule-based fallback."""

    name = 'optimal'

    def __init__(self, settings: ControllerSettings | None = None, params: ControlModelParams | None = None,
                 fault: FaultInjection | None = None, solver=None):
        self.settings = settings or ControllerSettings()
        self.params = params or ControlModelParams()
        self.fault = fault or FaultInjection()
        if solver is not None:
            self.solver = solver
        elif self.settings.solver == 'pmp':
            from aux_controller.pmp import PmpSolver
            self.solver = PmpSolver(self.settings, self.params)
        else:
            self.solver = NlpSolver(self.settings, self.params)
            self.solver.prepare()
        self.fallback = RuleBasedController(self.settings, self.params)
        self.guard = CoolantGuard(self.settings, self.params)
        self.solve_times_s: list[float] = []
        self.reset()

    def reset(self) -> None:
        self.solver.reset()
        self.guard.reset()
        self._plan: np.ndarray | None = None
        self._plan_x: np.ndarray | None = None     # the states the plan predicts (x1 = coolant - ambient, soc)
        self._plan_ambient_degc = math.nan
        self._plan_start_s = -math.inf
        self._next_solve_s = -math.inf
        self._fallback_reason = 'no plan yet'
        self._input_fault = True
        self.last_result: OcpResult | None = None
        self._status = ControllerStatus(controller=self.name, solver=self._solver_name(), success=False,
                                        fallback_active=True, fallback_reason=self._fallback_reason)

    def _solver_name(self) -> str:
        return 'pmp' if self.settings.solver == 'pmp' else f'nlp/{self.settings.nlp_backend}'

    def status(self) -> ControllerStatus:
        return self._status

    def _set_fallback(self, reason: str) -> None:
        self._fallback_reason = reason
        self._status.fallback_active = True
        self._status.fallback_reason = reason

    def update(self, t_s: float, state: PlantSnapshot, prediction: Prediction | None) -> ControllerStatus:
        """Check the inputs every call; solve when the control horizon has elapsed (or no plan exists)."""
        s = self.settings
        # State in the model's range? Prediction present and fresh? (checked at every call)
        lo, hi = MODEL_COOLANT_RANGE_DEGC
        reason = ''
        if not (math.isfinite(state.coolant_temp_degc) and math.isfinite(state.soc)
                and lo <= state.coolant_temp_degc <= hi and 0.0 <= state.soc <= 1.0):
            reason = f'state outside the model range (coolant {state.coolant_temp_degc} degC, soc {state.soc})'
        elif prediction is None:
            reason = 'no prediction'
        else:
            age = t_s - prediction.stamp_s
            if not (-s.step_s <= age <= s.prediction_max_age_s):
                reason = f'stale prediction ({age:.1f} s old, limit {s.prediction_max_age_s} s)'
        if reason:
            self._set_fallback(reason)
            self._input_fault = True
            return self._status
        if not self._input_fault and t_s + 1e-9 < self._next_solve_s and not self._off_plan(t_s, state):
            return self._status
        self._input_fault = False
        # Solve.
        shift = int(round((t_s - self._plan_start_s) / s.step_s)) if math.isfinite(self._plan_start_s) else 0
        self.solver.shift_warm_start(shift)
        offset = int(round(max(age, 0.0) / s.step_s))
        data = prediction.data.window(offset, s.n_steps)
        x0 = np.array([state.coolant_temp_degc - data.ambient_degc, state.soc])
        result = self.solver.solve_with_fallback(x0, data)
        elapsed = result.solve_time_s
        if self.fault.active(t_s):
            if self.fault.kind == 'fail':
                result.success, result.status = False, f'{result.status} (fault injected: fail)'
            else:
                elapsed += self.fault.delay_s
        self.solve_times_s.append(elapsed)
        self.last_result = result
        self._next_solve_s = t_s + s.control_horizon_s
        self._status = ControllerStatus(controller=self.name, solver=result.solver, status=result.status,
                                        success=result.success, iterations=result.iterations,
                                        solve_time_s=elapsed,
                                        predicted_cost_j=result.cost_j(s.generator_max_power_w))
        if not result.success or elapsed > s.time_budget_s:
            self._set_fallback(f'solve failed: {result.status}' if not result.success else
                               f'solve late: {elapsed * 1e3:.0f} ms > budget {s.time_budget_s * 1e3:.0f} ms')
            self._plan = None
            # Try again at the next step, not a whole control horizon later: the fallback lasts as
            # short as the solver allows. A failed solve restarts cold; a late one keeps its solution
            # as the warm start (shifted from now on).
            self._next_solve_s = t_s + s.step_s
            if result.success:
                self._plan_start_s = t_s
            else:
                self.solver.reset()
        else:
            self._plan = result.u.copy()
            self._plan_x = result.x.copy()
            self._plan_ambient_degc = data.ambient_degc
            self._plan_start_s = t_s
            self._fallback_reason = ''
        return self._status

    def _off_plan(self, t_s: float, state: PlantSnapshot) -> bool:
        """Has the measured state left the plan's predicted trajectory (model error, a disturbance the
        prediction missed)? Then the plan is re-optimised from the measurement now: the feedback that a
        fixed control horizon lacks between solves."""
        if self._plan is None or self._plan_x is None:
            return False
        s = self.settings
        k = int(round((t_s - self._plan_start_s) / s.step_s))
        if not 0 <= k < len(self._plan_x):
            return False
        temp_err = state.coolant_temp_degc - self._plan_ambient_degc - self._plan_x[k, 0]
        soc_err = state.soc - self._plan_x[k, 1]
        return abs(temp_err) > s.resolve_coolant_error_k or abs(soc_err) > s.resolve_soc_error

    def _plan_index(self, t_s: float) -> int:
        """The plan's stage that holds at t_s."""
        return max(int(math.floor((t_s - self._plan_start_s) / self.settings.step_s + 1e-9)), 0)

    def command_at(self, t_s: float, state: PlantSnapshot) -> Command:
        if self._status.fallback_active or self._plan is None:
            return self.guard.pass_through(t_s, state.coolant_temp_degc,
                                           self.fallback.command_at(t_s, state, mode='fallback'))
        k = min(self._plan_index(t_s), len(self._plan) - 1)
        u = clip_command(self._plan[k], self.settings)
        return Command(*self.guard.apply(t_s, state.coolant_temp_degc, u), 'optimal')

    def plan_ahead(self, t_s: float, n: int) -> list[tuple[float, float, float]]:
        """The next n commands of the current plan from t_s on (grid step_s), clipped into the input
        bounds, without the guard band (it acts on the measured state); [] in the fallback."""
        if self._plan is None or n <= 0 or self._status.fallback_active:
            return []
        k0 = self._plan_index(t_s)
        return [clip_command(self._plan[k], self.settings) for k in range(k0, min(k0 + n, len(self._plan)))]


def guard_weights(coolant_temp_degc: float, settings: ControllerSettings,
                  coolant_next_degc: float | None = None) -> tuple[float, float]:
    """How far the measured coolant (or its one-step extrapolation ``coolant_next_degc``, whichever is
    closer to the limit) has gone into the guard zone at the top and at the bottom, 0..1: nothing at
    2 g from a limit (the plan's own bound with the default 1 K margin), all at g (g = guard_band_k)."""
    g = settings.guard_band_k
    if g <= 0:
        return 0.0, 0.0
    t_next = coolant_temp_degc if coolant_next_degc is None else coolant_next_degc
    hot = max(coolant_temp_degc, t_next)
    cold = min(coolant_temp_degc, t_next)
    return (min(max((hot - (settings.coolant_max_degc - 2 * g)) / g, 0.0), 1.0),
            min(max(((settings.coolant_min_degc + 2 * g) - cold) / g, 0.0), 1.0))


def blend_command(u, w_hot: float, w_cold: float, settings: ControllerSettings) -> tuple[float, float, float]:
    """Pump and fan moved the fraction w_hot towards full cooling, or w_cold towards the least."""
    if w_hot >= w_cold:
        w, target = w_hot, (1.0, 1.0)
    else:
        w, target = w_cold, (settings.pump_min, settings.fan_min)
    if w <= 0.0:
        return u[0], u[1], u[2]
    return (1.0 - w) * u[0] + w * target[0], (1.0 - w) * u[1] + w * target[1], u[2]


class CoolantGuard:
    """The measured coolant temperature's say over the plan (the plan comes from a model that can be
    off). Near a limit pump and fan are blended towards full or least cooling (``guard_weights``, with
    the one-step extrapolation of the measured rate, so a rise of more than a kelvin per step is met
    before it crosses the limit); the blend engages at once and is released slowly (``guard_release_per_s``).
    A switch at one temperature made pump and fan chatter between the plan and full cooling every
    second on koblenz_trier: the engine-outlet temperature answers pump flow within a step, by up to
    2 K, so any memoryless rule with a narrow band cycles with a period of two steps.
    Near the bottom limit the rise of pump and fan is rate-limited, near the top their fall: the
    control model has no radiator state and no transport delay, while the plant's engine-outlet
    temperature answers a flow step at once. A pump step from its minimum to 0.8 after a long cool
    stretch flushed the cold radiator coolant into the engine and dropped the outlet temperature by
    4.4 K in one second (koblenz_trier at 3271 s, entering a retarder descent); a pump step from 1.0
    to 0.2 with 337 kW of retarder heat still coming raised it by 2.4 K in one second (3388 s, map
    prediction), each past the limit the plan had kept.
    What the guard adds to pump and fan power the generator adds too, so the buffer follows the plan
    (without it the extra cooling drew koblenz_trier's buffer below its limit at 6221 s).
    Its constants are settings: guard_band_k, guard_release_per_s, guard_slew_zone_k, guard_slew_per_s."""

    def __init__(self, settings: ControllerSettings, params: ControlModelParams | None = None):
        self.settings = settings
        self.params = params or ControlModelParams()
        self.reset()

    def reset(self) -> None:
        self._t_s = None
        self._temp_degc = math.nan
        self._u = None
        self._w = (0.0, 0.0)

    def observe(self, t_s: float, coolant_temp_degc: float, u12, w=(0.0, 0.0)) -> None:
        """Remember what was measured and applied (also while another controller commands)."""
        self._t_s, self._temp_degc = t_s, coolant_temp_degc
        self._u, self._w = (float(u12[0]), float(u12[1])), w

    def pass_through(self, t_s: float, coolant_temp_degc: float, cmd: Command) -> Command:
        """``cmd`` unchanged (another controller's, e.g. the fallback), remembered as applied."""
        self.observe(t_s, coolant_temp_degc, (cmd.pump_speed, cmd.fan_speed))
        return cmd

    def apply(self, t_s: float, coolant_temp_degc: float, u) -> tuple[float, float, float]:
        s = self.settings
        h = s.step_s
        dt = None if self._t_s is None else t_s - self._t_s
        fresh = dt is not None and 0.0 < dt <= 2.0 * h and math.isfinite(self._temp_degc)
        t_next = (coolant_temp_degc + (coolant_temp_degc - self._temp_degc) / dt * h) if fresh else None
        w_hot, w_cold = guard_weights(coolant_temp_degc, s, t_next)
        if fresh:
            w_hot = max(w_hot, self._w[0] - s.guard_release_per_s * dt)
            w_cold = max(w_cold, self._w[1] - s.guard_release_per_s * dt)
        u1, u2, u3 = blend_command(u, w_hot, w_cold, s)
        if fresh and s.guard_band_k > 0 and s.guard_slew_zone_k > 0:
            step = s.guard_slew_per_s * dt
            if coolant_temp_degc < s.coolant_min_degc + s.guard_slew_zone_k:
                u1 = min(u1, max(self._u[0] + step, s.pump_min))
                u2 = min(u2, max(self._u[1] + step, s.fan_min))
            elif coolant_temp_degc > s.coolant_max_degc - s.guard_slew_zone_k:
                u1 = max(u1, min(self._u[0] - step, 1.0))
                u2 = max(u2, min(self._u[1] - step, 1.0))
        self.observe(t_s, coolant_temp_degc, (u1, u2), (w_hot, w_cold))
        p = self.params
        extra = (psi_c(u1, u2, p) - psi_c(u[0], u[1], p)) / p.c8
        if extra > 0:
            u3 = min(u3 + extra, 1.0)
        return u1, u2, u3


def clip_command(u, settings: ControllerSettings) -> tuple[float, float, float]:
    """Solver output within its bounds up to the tolerance: clip it exactly into the input bounds."""
    return (float(min(max(u[0], settings.pump_min), 1.0)), float(min(max(u[1], settings.fan_min), 1.0)),
            float(min(max(u[2], 0.0), 1.0)))
