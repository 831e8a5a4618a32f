"""
The clairvoyant bound: one solve of (2) over the whole route with full knowledge.

The receding-horizon controller's problem (``NlpSolver``: model (1), its discretisation, input bounds,
pump floor, buffer power rows and stage cost, on the controller's grid) over all N stages of the route,
with three changes that make it a relaxation of every run the optimal controller can make on the
control model: the state bounds are the limits themselves (no margins, hard; L1-soft only when the
hard problem has no solution), the terminal condition (3) is replaced by the run ledger's own
end-of-route correction (the charge missing against the initial SOC bought back at the full price,
(x2(0) - x2(N)) / c8 generator-seconds, the coolant end state free), and nothing acts on the plan
(no guard). Its objective is then the SOC-corrected ledger figure a run reports, minimised over a set
that holds the optimal controller's trajectory on the model plant. The argument and the figures:
doc/controller.md, section 9.

On the control model (``replan_s=None``) the plan is applied open loop. Against the truth plant the
remaining route is re-solved every ``replan_s`` from the measured state, with the controller's
margins and ``CoolantGuard``: a reference there, not a bound (the model's error is not in it).
A grid coarser than the controller's (``step_s``, external variables block-averaged) is no longer a
relaxation of the 1 s problem and is kept only as a cheaper reference.
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from aux_common.interfaces import Command, ControllerStatus, PlantSnapshot
from aux_common.signals import ExternalSeries
from aux_controller.baselines import RuleBasedController
from aux_controller.guard import clip_command, CoolantGuard
from aux_controller.model import ControlModelParams
from aux_controller.nlp import NlpSolver
from aux_controller.problem import cold_running, cold_running_cost, cold_running_inputs, state_bounds
from aux_controller.settings import ControllerSettings

BOUND_REGULARISATION = 1e-6   # [-] electrical_regularisation of the bound (the controller's 1e-3 is not the ledger)
BOUND_MAX_ITERATIONS = 1000   # one solve of the whole route (measured: doc/controller.md, section 9)


def coarsen(data: ExternalSeries, factor: int) -> ExternalSeries:
    """Block means over ``factor`` samples (the last block padded by holding the last sample)."""
    if factor == 1:
        return data
    n = len(data)
    m = int(math.ceil(n / factor))
    idx = np.minimum(np.arange(m * factor), n - 1)
    v = data.v[idx].reshape(m, factor, -1).mean(axis=1)
    d = data.delta[idx].reshape(m, factor).mean(axis=1)
    b = None if data.braking_w is None else data.braking_w[idx].reshape(m, factor).mean(axis=1)
    return ExternalSeries(v, d, data.ambient_degc, b)   # delta: fraction of fuel-injected time in the step


class WholeRouteSolver(NlpSolver):
    """
    ``NlpSolver`` with the ledger's end-of-route correction as the terminal cost.

    (x2(0) - x2(N)) / c8 generator-seconds: the paid generation that brings the buffer back to its
    initial charge at the rate c8, the correction the run summaries add. No terminal rows.
    """

    def _terminal(self, x0, xn, band, g: list):
        return (x0[1] - xn[1] * self._xs[1]) / self.params.c8

    def _soft_state_solver(self) -> 'NlpSolver':
        if self._soft_states is None:
            self._soft_states = WholeRouteSolver(self.settings, self.params, self.n, self.backend,
                                                 state_constraints='soft', warm_instance=False)
        return self._soft_states


def bound_settings(base: ControllerSettings, step_s: float, n: int, margins: bool = False) -> ControllerSettings:
    """The controller's settings for the whole-route problem of n stages of step_s."""
    changes = {'step_s': step_s, 'horizon_s': n * step_s, 'control_horizon_s': n * step_s, 'grid': 'uniform',
               'max_iterations': BOUND_MAX_ITERATIONS, 'warm_max_iterations': BOUND_MAX_ITERATIONS,
               'state_constraints': 'hard_first', 'electrical_regularisation': BOUND_REGULARISATION}
    if not margins:
        changes.update(coolant_margin_k=0.0, soc_margin=0.0)
    return base.replace(**changes)


def ledger_cost_s(u3: np.ndarray, data: ExternalSeries, free_energy: str, settings: ControllerSettings,
                  step_s: float) -> float:
    """
    The plan's generation the ledger pays, in generator-seconds (no smoothing, no regularisation).
    'paper': while fuel is injected; 'braking': also the part beyond the braking power without fuel.
    """
    u3 = np.asarray(u3, dtype=float)
    paid = data.delta * u3
    if free_energy == 'braking' and data.braking_w is not None:
        p = settings.problem
        brake = data.braking_w * p.generator_efficiency / p.generator_max_power_w
        paid = paid + (1.0 - data.delta) * np.maximum(u3 - brake, 0.0)
    return float(step_s * np.sum(paid))


class ClairvoyantController:
    """The whole route planned in advance on the control model (re-planned every replan_s on the truth plant)."""

    name = 'clairvoyant'
    drive_variant = 'electric'
    uses_prediction = False

    def __init__(self, route: ExternalSeries, settings: ControllerSettings | None = None,
                 params: ControlModelParams | None = None, step_s: float | None = None,
                 replan_s: float | None = None):
        base = settings or ControllerSettings()
        self.base = base
        h = base.problem.step_s
        self.factor = 1 if step_s is None else max(1, int(round(step_s / h)))
        self.coarse = coarsen(route, self.factor)
        self.step_s = self.factor * h
        self.params = params or ControlModelParams()
        self.replan_s = replan_s
        self.fallback = RuleBasedController(base, self.params)
        self.guard = CoolantGuard(base, self.params)   # re-planning on the truth plant only
        self.solve_times_s: list[float] = []
        self.bound: dict | None = None
        self.reset()

    def reset(self) -> None:
        self.result = None
        self.guard.reset()
        self._start_k = 0
        self._next_s = 0.0
        self._status = ControllerStatus(controller=self.name, solver='nlp/fatrop', success=False)

    def status(self) -> ControllerStatus:
        return self._status

    def plan_ahead(self, t_s: float, n: int) -> list[tuple[float, float, float]]:
        """Not sent: the clairvoyant runs in-process only."""
        return []

    def change_supervision(self, settings: ControllerSettings) -> None:
        """Not while it runs: the clairvoyant plans the whole route once, in-process only."""
        raise NotImplementedError('clairvoyant: the supervision settings cannot change while it runs '
                                  '(it plans the whole route in advance; build a new one)')

    def update(self, t_s: float, state: PlantSnapshot, prediction=None) -> ControllerStatus:
        if t_s + 1e-9 < self._next_s:
            return self._status
        k0 = int(t_s // self.step_s)
        n = len(self.coarse) - k0
        if n < 2:
            self._next_s = float('inf')
            return self._status
        s = bound_settings(self.base, self.step_s, n, margins=self.replan_s is not None)
        solver = WholeRouteSolver(s, self.params, n_steps=n, state_constraints='hard')
        x0 = np.array([state.coolant_temp_degc - self.coarse.ambient_degc, state.soc])
        data = self.coarse.window(k0, n)
        if self.result is not None and self.result.success:
            shift = k0 - self._start_k
            xg = self.result.x[shift:shift + n + 1].copy()
            xg[0] = x0
            solver.adopt(SimpleNamespace(x=xg, u=self.result.u[shift:shift + n]), state_bounds(s, data.ambient_degc))
        r = solver.solve_with_fallback(x0, data)
        self.solve_times_s.append(r.solve_time_s)
        if r.success or self.result is None:
            self.result, self._start_k = r, k0
        if k0 == 0 and r.success:
            self.bound = self._bound(r, data, s)
        self._next_s = t_s + self.replan_s if self.replan_s else float('inf')
        ok = self.result.success
        self._status = ControllerStatus(controller=self.name, solver=r.solver, status=r.status,
                                        success=r.success, iterations=r.iterations, solve_time_s=r.solve_time_s,
                                        predicted_cost_j=r.cost_j(self.base.problem.generator_max_power_w),
                                        fallback_active=not ok,
                                        fallback_reason='' if ok else f'solve failed: {r.status}')
        return self._status

    def _bound(self, r, data: ExternalSeries, s: ControllerSettings) -> dict:
        """
        The bound's figures: the ledger's SOC-corrected engine energy of the plan [kWh], and how it was solved.

        With the setting cold_running also the cost's cold-running term of the plan (``cold_friction_kwh``), which
        the whole-route problem minimises with the ledger, and their sum (``energy_with_cold_running_kwh``).
        """
        p = s.problem
        paid_s = ledger_cost_s(r.u[:, 2], data, p.free_energy, s, self.step_s)
        soc_fix_s = (r.x[0, 1] - r.x[-1, 1]) / self.params.c8
        to_kwh = p.generator_max_power_w / p.generator_efficiency / 3.6e6
        extra = {}
        cr = cold_running(s)
        if cr is not None:   # the cost's cold-running term of the plan (smoothed, fuelled time only), beside the ledger
            inputs = cold_running_inputs(data, len(r.u), cr)
            cold_s = self.step_s * float(np.sum(cold_running_cost(s, cr, r.x[:len(r.u), 0], inputs.T, data.delta)))
            extra = {'cold_friction_kwh': cold_s * to_kwh,
                     'energy_with_cold_running_kwh': (paid_s + soc_fix_s + cold_s) * to_kwh}
        return {**extra, 'energy_from_engine_soc_corrected_kwh': (paid_s + soc_fix_s) * to_kwh,
                'ledger': 'physical' if p.free_energy == 'braking' else 'paper',
                'objective_kwh': r.objective * to_kwh, 'solver': r.solver, 'status': r.status,
                'iterations': r.iterations, 'solve_time_s': r.solve_time_s, 'stages': len(r.u),
                'step_s': self.step_s, 'violation_s': r.violation_s, 'soc_end': float(r.x[-1, 1])}

    def command_at(self, t_s: float, state: PlantSnapshot) -> Command:
        if self.result is None or not self.result.success:
            return self.guard.pass_through(t_s, state.coolant_temp_degc,
                                           self.fallback.command_at(t_s, state, mode='fallback'))
        k = min(int(math.floor(t_s / self.step_s + 1e-9)) - self._start_k, len(self.result.u) - 1)
        u = clip_command(self.result.u[max(k, 0)], self.base)
        if self.replan_s is None:
            return Command(*u, 'clairvoyant')   # the bound: the plan as solved
        return Command(*self.guard.apply(t_s, state.coolant_temp_degc, u), 'clairvoyant')
