"""
The clairvoyant bound: one solve of (2)-(3) over the whole route with full knowledge.

The same OCP as the receding-horizon controller (``NlpSolver``) over the full route length, on a
coarser grid (default 5 s; external variables averaged over each coarse step, delta as the fraction
of the step with fuel injected, which keeps J's weighting exact for a plan held over the step).
On the control model itself the plan is applied open loop; against the truth plant the whole
remaining route is re-solved every ``replan_s`` (default 600 s; shrinking horizon, warm-started from
the previous plan) from the measured state, and the optimal controller's ``CoolantGuard`` acts on the
plan. No causal controller on the same model can do better, up to the discretisation; against the
truth plant it is a reference, not a strict bound (figures: doc/controller.md, section 9).
"""
from __future__ import annotations

import math

import numpy as np

from aux_common.interfaces import Command, ControllerStatus, PlantSnapshot
from aux_common.signals import ExternalSeries
from aux_controller.baselines import RuleBasedController
from aux_controller.guard import clip_command, CoolantGuard
from aux_controller.model import ControlModelParams
from aux_controller.nlp import NlpSolver
from aux_controller.settings import ControllerSettings


def coarsen(data: ExternalSeries, factor: int) -> ExternalSeries:
    """Block means over ``factor`` samples (the last block padded by holding the last sample)."""
    n = len(data)
    m = int(math.ceil(n / factor))
    idx = np.minimum(np.arange(m * factor), n - 1)
    v = data.v[idx].reshape(m, factor, -1).mean(axis=1)
    d = data.delta[idx].reshape(m, factor).mean(axis=1)
    return ExternalSeries(v, d, data.ambient_degc)   # delta: fraction of fuel-injected time in the step


class ClairvoyantController:
    """The whole route planned in advance on the control model (re-planned every replan_s)."""

    name = 'clairvoyant'
    drive_variant = 'electric'
    uses_prediction = False

    def __init__(self, route: ExternalSeries, settings: ControllerSettings | None = None,
                 params: ControlModelParams | None = None, step_s: float = 5.0, replan_s: float | None = 600.0):
        base = settings or ControllerSettings()
        self.base = base
        self.factor = max(1, int(round(step_s / base.problem.step_s)))
        self.coarse = coarsen(route, self.factor)
        self.step_s = self.factor * base.problem.step_s
        self.params = params or ControlModelParams()
        self.replan_s = replan_s
        self.fallback = RuleBasedController(base, self.params)
        self.guard = CoolantGuard(base, self.params)   # the same safety layer as the optimal controller
        self.solve_times_s: list[float] = []
        self.reset()

    def _solver(self, n: int) -> NlpSolver:
        # The L1-soft state bounds (the whole route has stretches where the limits cannot be held) and
        # fatrop's mu_init 1e-2 of the runs its figures come from; one solve per re-plan, so the cheaper
        # hard-first problem of the receding-horizon controller would buy nothing here.
        s = self.base.replace(step_s=self.step_s, horizon_s=n * self.step_s, control_horizon_s=n * self.step_s,
                              max_iterations=max(self.base.solver.max_iterations, 500), state_constraints='soft',
                              barrier_init=1e-2)
        return NlpSolver(s, self.params, n_steps=n)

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
        solver = self._solver(n)
        x0 = np.array([state.coolant_temp_degc - self.coarse.ambient_degc, state.soc])
        data = self.coarse.window(k0, n)
        guess = None
        if self.result is not None and self.result.success:
            shift = k0 - self._start_k
            from aux_controller.problem import state_bounds
            xg = self.result.x[shift:shift + n + 1].copy()
            xg[0] = x0
            guess = solver.pack(xg, self.result.u[shift:shift + n], state_bounds(solver.settings, data.ambient_degc))
        r = solver.solve(x0, data, guess=guess)
        if not r.success:
            r2 = solver.solve(x0, data, backend='ipopt')
            r2.solve_time_s += r.solve_time_s
            r = r2
        self.solve_times_s.append(r.solve_time_s)
        if r.success or self.result is None:
            self.result, self._start_k = r, k0
        self._next_s = t_s + self.replan_s if self.replan_s else float('inf')
        self._status = ControllerStatus(controller=self.name, solver=r.solver, status=r.status,
                                        success=r.success, iterations=r.iterations, solve_time_s=r.solve_time_s,
                                        predicted_cost_j=r.cost_j(self.base.problem.generator_max_power_w),
                                        fallback_active=not self.result.success,
                                        fallback_reason='' if self.result.success else f'solve failed: {r.status}')
        return self._status

    def command_at(self, t_s: float, state: PlantSnapshot) -> Command:
        if self.result is None or not self.result.success:
            return self.guard.pass_through(t_s, state.coolant_temp_degc,
                                           self.fallback.command_at(t_s, state, mode='fallback'))
        k = min(int(t_s // self.step_s) - self._start_k, len(self.result.u) - 1)
        u = clip_command(self.result.u[max(k, 0)], self.base)
        return Command(*self.guard.apply(t_s, state.coolant_temp_degc, u), 'clairvoyant')
