"""The clairvoyant bound: one solve of (2)-(3) over the whole route with full knowledge.

The same OCP as the receding-horizon controller (``NlpSolver``) over the full route length, on a
coarser grid (default 5 s; external variables averaged over each coarse step, delta as the fraction
of the step with fuel injected, which keeps J's weighting exact for a plan held over the step).
The plan is then applied open loop, step by step. No causal controller on the same model can do
better, up to the discretisation.
"""
from __future__ import annotations

import math

import numpy as np

from aux_plant.control_model import ControlModelParams
from aux_controller.baselines import Command, ControllerStatus, PlantSnapshot, RuleBasedController
from aux_controller.ocp import HorizonData, NlpSolver
from aux_controller.settings import ControllerSettings


def coarsen(data: HorizonData, factor: int) -> HorizonData:
    """Block means over ``factor`` samples (the last block padded by holding the last sample)."""
    n = len(data)
    m = int(math.ceil(n / factor))
    idx = np.minimum(np.arange(m * factor), n - 1)
    v = data.v[idx].reshape(m, factor, -1).mean(axis=1)
    d = data.delta[idx].reshape(m, factor).mean(axis=1)
    return HorizonData(v, d, data.ambient_degc)   # delta: fraction of fuel-injected time in the step


class ClairvoyantController:
    name = 'clairvoyant'

    def __init__(self, route: HorizonData, settings: ControllerSettings | None = None,
                 params: ControlModelParams | None = None, step_s: float = 5.0):
        base = settings or ControllerSettings()
        factor = max(1, int(round(step_s / base.step_s)))
        self.coarse = coarsen(route, factor)
        n = len(self.coarse)
        self.step_s = factor * base.step_s
        self.settings = base.replace(step_s=self.step_s, horizon_s=n * self.step_s,
                                     control_horizon_s=n * self.step_s, max_iterations=max(base.max_iterations, 500))
        self.params = params or ControlModelParams()
        self.solver = NlpSolver(self.settings, self.params, n_steps=n)
        self.fallback = RuleBasedController(base, self.params)
        self.result = None
        self._status = ControllerStatus(controller=self.name, solver='nlp/fatrop', success=False)

    def reset(self) -> None:
        self.result = None

    def status(self) -> ControllerStatus:
        return self._status

    def update(self, t_s: float, state: PlantSnapshot, prediction=None) -> ControllerStatus:
        if self.result is None:
            x0 = np.array([state.coolant_temp_degc - self.coarse.ambient_degc, state.soc])
            self.result = self.solver.solve_with_fallback(x0, self.coarse)
            r = self.result
            self._status = ControllerStatus(controller=self.name, solver=r.solver, status=r.status,
                                            success=r.success, iterations=r.iterations, solve_time_s=r.solve_time_s,
                                            predicted_cost_j=r.cost_j(self.settings.generator_max_power_w),
                                            fallback_active=not r.success,
                                            fallback_reason='' if r.success else f'solve failed: {r.status}')
        return self._status

    def command_at(self, t_s: float, state: PlantSnapshot) -> Command:
        if self.result is None or not self.result.success:
            return self.fallback.command_at(t_s, state, mode='fallback')
        k = min(int(t_s // self.step_s), len(self.result.u) - 1)
        u = self.result.u[k]
        return Command(float(u[0]), float(u[1]), float(u[2]), 'clairvoyant')
