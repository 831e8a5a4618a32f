"""
The receding-horizon optimal controller (section 4.2.1) with its safety fallback.

Every control horizon tc the problem (2)-(3) is solved over the prediction horizon tp from the
measured state with the predicted external variables; the first tc of the plan is applied. A failed
solve, a solve later than the time budget, a missing or stale prediction, or a measured state outside
the model's range switches to the ``rule_based`` controller at once (reported in the status) and the
next successful solve returns to optimal control. Between solves the measured coolant temperature
has the last word near its limits (``CoolantGuard``: a blend towards full or least cooling, engaged at
once, released slowly, and near a limit a rate limit on pump and fan moving towards it). The fallback
takes over without a step up in the radiator flow (``CoolantGuard.hand_over``: a step from the plan's
low flow flushes the cold radiator into the engine, doc/controller.md, section 8).

Interface shared by all controllers: ``reset()``, ``update(t_s, state, prediction) -> ControllerStatus``,
``command_at(t_s, state) -> Command | None``, ``status()``. The measured choices (tc, early re-solve,
time budget): doc/controller.md, section 7. Beyond the prediction's trusted horizon the forecast's
fuel flag counts as fuel injected (``distrust_beyond``: nothing beyond it is assumed free;
doc/predictor.md, section 7).

Solving ahead (``solve_ahead_s`` > 0): the next scheduled solve starts that long before it is due, in a
worker thread, from the plan's predicted state at its time and the prediction in hand; at its time the
controller waits for it and takes it as if solved then, or discards it (state off the plan, an input
fault) and solves from the measurement (the advanced-step idea, Zavala and Biegler 2009; doc/controller.md 7).
"""
from __future__ import annotations

import concurrent.futures
import dataclasses
import math
import time

import numpy as np

from aux_common.interfaces import Command, ControllerStatus, PlantSnapshot, Prediction
from aux_common.signals import ExternalSeries
from aux_controller.baselines import RuleBasedController
from aux_controller.guard import clip_command, CoolantGuard
from aux_controller.model import ControlModelParams
from aux_controller.nlp import NlpSolver
from aux_controller.problem import OcpResult
from aux_controller.settings import ControllerSettings

# The model's range: outside it the control model is not trusted (estimates).
MODEL_COOLANT_RANGE_DEGC = (0.0, 120.0)


def distrust_beyond(data: ExternalSeries, trusted_s: float, step_s: float) -> ExternalSeries:
    """The series with delta = 1 (fuel injected) from the first step starting at or past trusted_s."""
    first = max(0, math.ceil(trusted_s / step_s - 1e-9)) if math.isfinite(trusted_s) else len(data)
    if first >= len(data):
        return data
    delta = np.asarray(data.delta, dtype=float).copy()
    delta[first:] = 1.0
    return ExternalSeries(data.v, delta, data.ambient_degc, data.braking_w, data.engine_speed_rad_per_s,
                          data.end_step)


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


@dataclasses.dataclass
class _Ahead:
    """A solve started before its time: due at due_s, from x0 over data; the solver's warm state before it."""

    due_s: float
    x0: np.ndarray
    data: ExternalSeries
    n: int
    extra: int
    prediction: Prediction
    warm: object
    future: concurrent.futures.Future


class OptimalController:
    """Receding-horizon energy-optimal control with the rule-based fallback."""

    name = 'optimal'
    drive_variant = 'electric'
    uses_prediction = True

    def __init__(self, settings: ControllerSettings | None = None, params: ControlModelParams | None = None,
                 fault: FaultInjection | None = None, solver=None):
        self.settings = settings or ControllerSettings()
        self.params = params or ControlModelParams()
        self.fault = fault or FaultInjection()
        if solver is not None:
            self.solver = solver
        elif self.settings.solver.method == 'pmp':
            from aux_controller.pmp import PmpSolver
            self.solver = PmpSolver(self.settings, self.params)
        else:
            self.solver = NlpSolver(self.settings, self.params)
            self.solver.prepare()
        self.fallback = RuleBasedController(self.settings, self.params)
        self.guard = CoolantGuard(self.settings, self.params)
        self.solve_times_s: list[float] = []
        self._pool: concurrent.futures.ThreadPoolExecutor | None = None   # the solve-ahead worker (one thread)
        self._ahead: _Ahead | None = None
        self.ahead_taken = 0       # solves started ahead and taken at their time
        self.ahead_discarded = 0   # solves started ahead and discarded (off the plan, an input fault, ...)
        self.ahead_wait_s = 0.0    # [s] wall time spent waiting at their time for solves started ahead
        self.ahead_solve_s = 0.0   # [s] the solve time of those taken (what waiting for each at its time would cost)
        self.reset()

    def reset(self) -> None:
        self._drop_ahead()
        self.solver.reset()
        self.guard.reset()
        self._plan: np.ndarray | None = None
        self._plan_x: np.ndarray | None = None     # the states the plan predicts (x1 = coolant - ambient, soc)
        self._plan_ambient_degc = math.nan
        self._plan_start_s = -math.inf
        self._next_solve_s = -math.inf
        self._late_solves = 0   # consecutive solves later than the time budget (their retry backs off)
        self._fallback_reason = 'no plan yet'
        self._input_fault = True
        self._short_lookahead_told = False   # a prediction too short for the look-ahead is reported once per run
        self.last_result: OcpResult | None = None
        self._status = ControllerStatus(controller=self.name, solver=self._solver_name(), success=False,
                                        fallback_active=True, fallback_reason=self._fallback_reason)

    def change_supervision(self, settings: ControllerSettings) -> None:
        """
        Take the supervision settings of ``settings`` from now on (the node's runtime parameter changes).

        Time budget, prediction age, re-solve thresholds, control horizon, guard.

        The problem and the solver options must be the ones the solver was built with (a ValueError
        otherwise); the plan in force is kept.
        """
        if settings.problem != self.settings.problem or settings.solver != self.settings.solver:
            raise ValueError('only the supervision settings can change while the controller runs')
        # A solve started ahead is kept (it uses only the problem and the solver, which do not change); it is
        # judged at its time by the new settings.
        self.settings = settings
        self.guard.settings = settings
        self.fallback.settings = settings

    def close(self) -> None:
        """Wait for a solve started ahead (discarded) and end the worker thread."""
        self._drop_ahead()
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def _solver_name(self) -> str:
        return 'pmp' if self.settings.solver.method == 'pmp' else f'nlp/{self.settings.solver.nlp_backend}'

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
            if not (-s.problem.step_s <= age <= s.supervision.prediction_max_age_s):
                reason = f'stale prediction ({age:.1f} s old, limit {s.supervision.prediction_max_age_s} s)'
        if reason:
            self._drop_ahead()
            self._set_fallback(reason)
            self._input_fault = True
            return self._status
        if not self._input_fault and t_s + 1e-9 < self._next_solve_s and not self._off_plan(t_s, state):
            self._start_ahead(t_s, prediction)
            return self._status
        ahead = self._take_ahead(t_s, state)
        self._input_fault = False
        if ahead is not None:
            result, data, n, extra, prediction = ahead.future.result(), ahead.data, ahead.n, ahead.extra, \
                ahead.prediction
        else:
            # Solve.
            shift = (int(round((t_s - self._plan_start_s) / s.problem.step_s)) if math.isfinite(self._plan_start_s)
                     else 0)
            self.solver.shift_warm_start(shift)
            data, n, extra = self._window(prediction, age)
            x0 = np.array([state.coolant_temp_degc - data.ambient_degc, state.soc])
            result = self.solver.solve_with_fallback(x0, data)
        return self._finish(t_s, result, data, n, extra, prediction)

    def _window(self, prediction: Prediction, age: float) -> tuple[ExternalSeries, int, int]:
        """The prediction from age s after its stamp on (the solve's data); the horizon's and look-ahead's steps."""
        s = self.settings
        offset = int(round(max(age, 0.0) / s.problem.step_s))
        # 'lookahead', 'threshold' (nlp): the prediction past the horizon too, as far as it reaches (never padded:
        # a held sample there could be a fuel cut that is not predicted)
        n, extra = s.problem.n_steps, s.problem.lookahead_steps if getattr(self.solver, 'lookahead', False) else 0
        length = n + min(extra, max(len(prediction.data) - offset - n, 0))
        data = distrust_beyond(prediction.data.window(offset, length),
                               prediction.trusted_horizon_s - max(age, 0.0), s.problem.step_s)
        return data, n, extra

    def _start_ahead(self, t_s: float, prediction: Prediction) -> None:
        """
        Start the next scheduled solve now in the worker thread, if it is time and it can start ahead.

        Only while a valid plan is followed, from the plan's predicted state at the solve's time, with the
        prediction in hand if it is fresh then and covers the horizon from then on; otherwise the solve is made
        at its time as without solving ahead. The warm start is shifted to the solve's time first.
        """
        s = self.settings
        lead, due = s.supervision.solve_ahead_s, self._next_solve_s
        if (lead <= 0.0 or self._ahead is not None or self._plan is None or self._plan_x is None
                or self._status.fallback_active or not math.isfinite(due) or t_s + 1e-9 < due - lead
                or not hasattr(self.solver, 'warm_state')):
            return
        k = int(round((due - self._plan_start_s) / s.problem.step_s))
        age = due - prediction.stamp_s
        if (not 0 < k < len(self._plan_x) or not -s.problem.step_s <= age <= s.supervision.prediction_max_age_s
                or int(round(max(age, 0.0) / s.problem.step_s)) + s.problem.n_steps > len(prediction.data)):
            return
        warm = self.solver.warm_state()
        self.solver.shift_warm_start(k)
        data, n, extra = self._window(prediction, age)
        # the plan's x1 is the coolant over the plan's ambient; the solve's over its prediction's
        x0 = np.array([self._plan_x[k, 0] + self._plan_ambient_degc - data.ambient_degc, self._plan_x[k, 1]])
        if self._pool is None:
            self._pool = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix='solve-ahead')
        future = self._pool.submit(self.solver.solve_with_fallback, x0, data)
        self._ahead = _Ahead(due, x0, data, n, extra, prediction, warm, future)

    def _take_ahead(self, t_s: float, state: PlantSnapshot) -> _Ahead | None:
        """
        At a solve: the solve started ahead if it is the one due now (its time, no input fault, state on the plan).

        Otherwise it is waited for and discarded, the solver's warm state as before it, and None returned.
        """
        ahead = self._ahead
        if ahead is None:
            return None
        if (not self._input_fault and abs(t_s - ahead.due_s) < 0.5 * self.settings.problem.step_s
                and not self._off_plan(t_s, state)):
            t0 = time.perf_counter()
            concurrent.futures.wait([ahead.future])
            self.ahead_wait_s += time.perf_counter() - t0
            self.ahead_solve_s += ahead.future.result().solve_time_s
            self._ahead = None
            self.ahead_taken += 1
            return ahead
        self._drop_ahead()
        return None

    def _drop_ahead(self) -> None:
        """Wait for a solve started ahead, if any, and discard it: the solver's warm state as before it."""
        ahead = self._ahead
        if ahead is None:
            return
        concurrent.futures.wait([ahead.future])
        self._ahead = None
        self.ahead_discarded += 1
        self.solver.restore_warm_state(ahead.warm)

    def _finish(self, t_s: float, result: OcpResult, data: ExternalSeries, n: int, extra: int,
                prediction: Prediction) -> ControllerStatus:
        """Take a solve made for t_s: its status, the time budget, the plan or the fallback."""
        s = self.settings
        elapsed = result.solve_time_s
        if self.fault.active(t_s):
            if self.fault.kind == 'fail':
                result.success, result.status = False, f'{result.status} (fault injected: fail)'
            else:
                elapsed += self.fault.delay_s
        self.solve_times_s.append(elapsed)
        self.last_result = result
        self._next_solve_s = t_s + s.supervision.control_horizon_s
        status = result.status
        if data.engine_speed_rad_per_s is None and getattr(self.solver, 'rating', None) is not None:
            status += (f' (no engine speed predicted: u3 bound {s.problem.generator_command_max:.3g}, '
                       'the rating at cruise)')
        if extra and len(prediction.data) < n + extra and not self._short_lookahead_told:
            self._short_lookahead_told = True
            status += (f' (prediction {len(prediction.data) * s.problem.step_s:g} s, the horizon and look-ahead '
                       f'{(n + extra) * s.problem.step_s:g} s: the terminal price from what it holds, the rest '
                       'counted as fuel injected)')
        self._status = ControllerStatus(controller=self.name, solver=result.solver, status=status,
                                        success=result.success, iterations=result.iterations,
                                        solve_time_s=elapsed,
                                        predicted_cost_j=result.cost_j(s.problem.generator_max_power_w))
        late = elapsed > s.supervision.time_budget_s
        self._late_solves = self._late_solves + 1 if late else 0
        if not result.success or late:
            self._set_fallback(f'solve failed: {result.status}' if not result.success else
                               f'solve late: {elapsed * 1e3:.0f} ms > budget '
                               f'{s.supervision.time_budget_s * 1e3:.0f} ms')
            self._plan = None
            # A failed solve is tried again at the next step, not a whole control horizon later: the
            # fallback lasts as short as the solver allows; it restarts cold. A late one keeps its solution
            # as the warm start (shifted from now on), and its retry backs off: 1, 2, 4, ... steps after
            # consecutive late solves, at most a control horizon, so a slow stretch is not solved at every
            # step (doc/controller.md, section 7).
            retry_s = s.problem.step_s
            if late:
                retry_s = min(s.problem.step_s * 2.0 ** min(self._late_solves - 1, 60),
                              max(s.supervision.control_horizon_s, s.problem.step_s))
            self._next_solve_s = t_s + retry_s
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
        """
        Has the measured state left the plan's predicted trajectory?
        Model error or a disturbance the prediction missed: then the plan is re-optimised from the
        measurement now, the feedback that a fixed control horizon lacks between solves.
        """
        if self._plan is None or self._plan_x is None:
            return False
        s = self.settings
        k = int(round((t_s - self._plan_start_s) / s.problem.step_s))
        if not 0 <= k < len(self._plan_x):
            return False
        temp_err = state.coolant_temp_degc - self._plan_ambient_degc - self._plan_x[k, 0]
        soc_err = state.soc - self._plan_x[k, 1]
        return abs(temp_err) > s.supervision.resolve_coolant_error_k or abs(soc_err) > s.supervision.resolve_soc_error

    def _plan_index(self, t_s: float) -> int:
        """The plan's stage that holds at t_s."""
        return max(int(math.floor((t_s - self._plan_start_s) / self.settings.problem.step_s + 1e-9)), 0)

    def command_at(self, t_s: float, state: PlantSnapshot) -> Command:
        if self._status.fallback_active or self._plan is None:
            return self.guard.hand_over(t_s, state.coolant_temp_degc,
                                        self.fallback.command_at(t_s, state, mode='fallback'))
        k = min(self._plan_index(t_s), len(self._plan) - 1)
        u = clip_command(self._plan[k], self.settings)
        return Command(*self.guard.apply(t_s, state.coolant_temp_degc, u), 'optimal')

    def plan_ahead(self, t_s: float, n: int) -> list[tuple[float, float, float]]:
        """
        The next n commands of the current plan from t_s on (grid step_s); [] in the fallback.
        Clipped into the input bounds, without the guard band (it acts on the measured state).
        """
        if self._plan is None or n <= 0 or self._status.fallback_active:
            return []
        k0 = self._plan_index(t_s)
        return [clip_command(self._plan[k], self.settings) for k in range(k0, min(k0 + n, len(self._plan)))]
