"""
Solving ahead (``solve_ahead_s``): the next scheduled solve started before its time from the plan's predicted state.

A stand-in solver with a known plan on a 2 s grid: a solve at t = 10 s, the next one due at 30 s (tc 20 s), started
6 s ahead, at 24 s. Its initial state, its prediction window, the warm-start shift, the discarding when the state
leaves the plan, a reset with a solve pending, and the fallback to the solve at its time.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from aux_common.interfaces import PlantSnapshot, Prediction
from aux_controller.guard import clip_command
from aux_controller.problem import OcpResult
from aux_controller.receding_horizon import FaultInjection, OptimalController
from aux_controller.scenarios import route_profile
from aux_controller.settings import ControllerSettings, SettingsError

STEP_S = 2.0
S = ControllerSettings().replace(horizon_s=120.0, step_s=STEP_S, control_horizon_s=20.0, guard_band_k=0.0,
                                 time_budget_s=30.0, solve_ahead_s=6.0)
N = S.problem.n_steps
ROUTE = route_profile(600.0, STEP_S, seed=3)
X1_PER_STAGE_K = 0.5
SOC_PER_STAGE = 0.004


class PlanSolver:
    """A stand-in solver: a plan that depends on x0 and the data; it records its calls (and may sleep in the solve)."""

    rating = None

    def __init__(self, sleep_s=0.0):
        self.sleep_s = sleep_s
        self.solves, self.shifts, self.log = [], [], []
        self.warm = 0          # a stand-in warm state: the number of solves and shifts made
        self.restored = []

    def reset(self):
        self.log.append('reset')
        self.warm = 0

    def warm_state(self):
        return self.warm

    def restore_warm_state(self, state):
        self.restored.append(state)
        self.warm = state

    def shift_warm_start(self, n_shift):
        self.shifts.append(n_shift)
        self.warm += 1

    def solve_with_fallback(self, x0, data):
        if self.sleep_s:
            time.sleep(self.sleep_s)
        self.warm += 1
        self.solves.append((np.array(x0, dtype=float), data))
        n = len(data)
        k = np.arange(n) / n
        u = np.column_stack([0.2 + 0.6 * k + 0.01 * data.v[:n, 0] / (1.0 + np.abs(data.v[:n, 0])),
                             0.1 + 0.5 * k, 0.9 - 0.8 * k + 0.001 * x0[0]])
        stages = np.arange(n + 1)
        x = np.column_stack([x0[0] + X1_PER_STAGE_K * stages, x0[1] + SOC_PER_STAGE * stages])
        self.log.append('solve-end')
        return OcpResult(solver='stand-in', status='ok', success=True, iterations=1, solve_time_s=1e-3, step_s=STEP_S,
                         x=x, u=u, cost_s=0.0, objective=0.0, violation_s=0.0, max_violation={},
                         terminal_residual=np.zeros(2))


def _snap(t, temp=85.0, soc=0.55):
    return PlantSnapshot(t, temp, soc, 25.0, 1200.0)


def _pred(stamp_s, length=N + 10, ambient_degc=None):
    data = ROUTE.window(int(round(stamp_s / STEP_S)), length)
    if ambient_degc is not None:
        data = dataclasses.replace(data, ambient_degc=ambient_degc)
    return Prediction(stamp_s, data)


def _on_plan(ctrl, t_s):
    """The coolant [degC] and charge the plan in force predicts at t_s."""
    k = int(round((t_s - ctrl._plan_start_s) / STEP_S))
    return ctrl._plan_x[k, 0] + ctrl._plan_ambient_degc, ctrl._plan_x[k, 1]


def _controller(settings=S, **kw):
    solver = PlanSolver(**kw)
    ctrl = OptimalController(settings, solver=solver)
    ctrl.update(10.0, _snap(10.0), _pred(10.0))
    assert len(solver.solves) == 1 and not ctrl.status().fallback_active
    return ctrl, solver


def test_the_solve_starts_lead_seconds_ahead_from_the_plans_state_and_is_taken_at_its_time():
    # The prediction stamped at 20 s has its ambient 5 K below the plan's (25 degC): x1 = coolant - that ambient.
    ctrl, solver = _controller()
    plan = ctrl._plan.copy()
    for t in (12.0, 14.0, 16.0, 18.0, 20.0, 22.0):
        ctrl.update(t, _snap(t, *_on_plan(ctrl, t)), _pred(10.0 * (t // 10.0), ambient_degc=20.0))
    assert len(solver.solves) == 1 and solver.shifts == [0]
    ctrl.update(24.0, _snap(24.0, *_on_plan(ctrl, 24.0)), _pred(20.0, ambient_degc=20.0))
    ctrl._ahead.future.result()   # the solve has run in the worker; the plan in force is still the old one
    assert len(solver.solves) == 2 and len(ctrl.solve_times_s) == 1
    x0, data = solver.solves[1]
    # by hand: the plan from 85 degC, 0.55 at 10 s climbs 0.5 K and 0.004 a stage; at 30 s (stage 10) 90 degC, 0.59
    np.testing.assert_allclose(x0, [90.0 - 20.0, 0.59])
    assert solver.shifts == [0, 10]   # the warm start shifted to 30 s, not to 24 s
    want = _pred(20.0, ambient_degc=20.0).data.window(5, N)   # the 20 s prediction from 30 s on
    np.testing.assert_array_equal(data.v, want.v)
    np.testing.assert_array_equal(data.delta, want.delta)
    # while it is pending: the old plan's stage
    c = ctrl.command_at(26.0, _snap(26.0))
    assert (c.pump_speed, c.fan_speed, c.generator_power) == clip_command(plan[8], S)
    ctrl.update(26.0, _snap(26.0, *_on_plan(ctrl, 26.0)), _pred(20.0, ambient_degc=20.0))
    ctrl.update(28.0, _snap(28.0, *_on_plan(ctrl, 28.0)), _pred(20.0, ambient_degc=20.0))
    assert len(ctrl.solve_times_s) == 1 and ctrl._plan_start_s == 10.0
    ctrl.update(30.0, _snap(30.0, *_on_plan(ctrl, 30.0)), _pred(30.0, ambient_degc=20.0))
    assert len(solver.solves) == 2 and len(ctrl.solve_times_s) == 2   # taken, not solved again
    assert ctrl._plan_start_s == 30.0 and ctrl.ahead_taken == 1 and ctrl.ahead_discarded == 0
    assert ctrl.ahead_solve_s == pytest.approx(1e-3)   # the solve's own time, counted as taken
    np.testing.assert_array_equal(ctrl._plan_x, ctrl.last_result.x)
    assert ctrl._next_solve_s == 50.0


@pytest.mark.parametrize('t_off', [26.0, 30.0])
def test_a_state_off_the_plan_while_pending_or_at_its_time_is_solved_for_from_the_measurement(t_off):
    ctrl, solver = _controller()
    for t in np.arange(12.0, t_off, STEP_S):
        ctrl.update(t, _snap(t, *_on_plan(ctrl, t)), _pred(10.0 * (t // 10.0)))
    ctrl._ahead.future.result()
    assert len(solver.solves) == 2 and solver.restored == []
    temp, soc = _on_plan(ctrl, t_off)
    ctrl.update(t_off, _snap(t_off, temp + 2.0, soc), _pred(10.0 * (t_off // 10.0)))
    assert len(solver.solves) == 3 and ctrl.ahead_discarded == 1 and ctrl.ahead_taken == 0
    np.testing.assert_allclose(solver.solves[2][0], [temp + 2.0 - ROUTE.ambient_degc, soc])
    # the warm state back to before the solve ahead (one shift, one solve), then shifted from 10 s to now
    assert solver.restored == [2]
    assert solver.shifts[-1] == int(round((t_off - 10.0) / STEP_S))
    assert ctrl._plan_start_s == t_off and ctrl._next_solve_s == t_off + 20.0


def _run(solver_sleep_s, fault=None, settings=S, until_s=120.0):
    solver = PlanSolver(sleep_s=solver_sleep_s)
    ctrl = OptimalController(settings, solver=solver, fault=fault)
    rng = np.random.default_rng(7)
    plans, statuses, commands = [], [], []
    for t in np.arange(10.0, until_s, STEP_S):
        if ctrl._plan is None:
            temp, soc = 85.0, 0.55
        else:
            temp, soc = _on_plan(ctrl, min(t, ctrl._plan_start_s + STEP_S * (len(ctrl._plan_x) - 1)))
        temp += rng.normal(0.0, 0.8)   # now and then off the plan by more than 1.5 K
        st = ctrl.update(t, _snap(t, temp, soc), _pred(10.0 * (t // 10.0)))
        statuses.append((st.success, st.fallback_active, st.fallback_reason, st.solve_time_s))
        plans.append(None if ctrl._plan is None else ctrl._plan.copy())
        c = ctrl.command_at(t, _snap(t, temp, soc))
        commands.append((c.pump_speed, c.fan_speed, c.generator_power, c.mode))
    ctrl.close()
    return plans, statuses, commands, [x0 for x0, _ in solver.solves], (ctrl.ahead_taken, ctrl.ahead_discarded)


FAULTS = [None, FaultInjection('fail', 50.0, 52.0), FaultInjection('slow', 50.0, 70.0, delay_s=40.0)]


@pytest.mark.parametrize('fault', FAULTS)
def test_the_plans_do_not_depend_on_how_long_the_solve_in_the_worker_takes(fault):
    quick = _run(0.0, fault)
    slow = _run(0.02, fault)
    assert quick[4][0] > 0 and quick[4][1] > 0     # solves were taken ahead and discarded
    assert quick[4] == slow[4]
    for a, b in zip(quick[0], slow[0]):
        assert (a is None) == (b is None)
        if a is not None:
            np.testing.assert_array_equal(a, b)
    assert quick[1] == slow[1] and quick[2] == slow[2]
    assert len(quick[3]) == len(slow[3]) and all(np.array_equal(a, b) for a, b in zip(quick[3], slow[3]))


@pytest.mark.parametrize('fault', [FaultInjection('fail', 30.0, 32.0), FaultInjection('slow', 30.0, 32.0, 40.0)])
def test_a_solve_taken_ahead_fails_or_is_late_at_its_time_as_a_solve_made_then(fault):
    ctrl, solver = _controller()
    ctrl.fault = fault
    for t in np.arange(12.0, 30.0, STEP_S):
        ctrl.update(t, _snap(t, *_on_plan(ctrl, t)), _pred(10.0 * (t // 10.0)))
    st = ctrl.update(30.0, _snap(30.0, *_on_plan(ctrl, 30.0)), _pred(30.0))
    assert ctrl.ahead_taken == 1 and st.fallback_active and ctrl._plan is None
    assert st.fallback_reason.startswith('solve failed' if fault.kind == 'fail' else 'solve late')
    # and nothing starts ahead in the fallback: the retry is a solve at its time, from the measurement
    ctrl.update(32.0, _snap(32.0, 86.0, 0.5), _pred(30.0))
    assert len(solver.solves) == 3 and ctrl._ahead is None
    np.testing.assert_allclose(solver.solves[2][0], [86.0 - ROUTE.ambient_degc, 0.5])


def test_with_the_states_on_the_plan_solving_ahead_solves_what_the_solve_at_its_time_would():
    # Measured state = the plan's state, the predictions windows of one route: the same x0 and data either way.
    on = _controller()
    off = _controller(S.replace(solve_ahead_s=0.0))
    for t in np.arange(12.0, 92.0, STEP_S):
        for ctrl, _ in (on, off):
            ctrl.update(t, _snap(t, *_on_plan(ctrl, t)), _pred(10.0 * (t // 10.0)))
    on[0].close()
    assert on[0].ahead_taken == 4 and off[0].ahead_taken == 0
    assert len(on[1].solves) == len(off[1].solves) == 5
    for (xa, da), (xb, db) in zip(on[1].solves, off[1].solves):
        np.testing.assert_allclose(xa, xb, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(da.v, db.v)
    assert on[1].shifts == off[1].shifts == [0, 10, 10, 10, 10]


def test_a_reset_or_close_with_a_solve_pending_waits_for_it_first():
    for end in ('reset', 'close'):
        ctrl, solver = _controller(sleep_s=0.05)
        for t in np.arange(12.0, 26.0, STEP_S):
            ctrl.update(t, _snap(t, *_on_plan(ctrl, t)), _pred(10.0 * (t // 10.0)))
        assert ctrl._ahead is not None
        getattr(ctrl, end)()
        assert solver.log[-2:] == (['solve-end', 'reset'] if end == 'reset' else ['solve-end', 'solve-end'])
        assert ctrl._ahead is None and ctrl.ahead_discarded == 1
        if end == 'reset':   # after it: no plan, a solve from the measurement at once
            ctrl.update(26.0, _snap(26.0, 80.0, 0.5), _pred(20.0))
            np.testing.assert_allclose(solver.solves[-1][0], [80.0 - ROUTE.ambient_degc, 0.5])
            ctrl.close()


def test_a_change_of_the_supervision_settings_keeps_the_pending_solve_and_judges_it_by_the_new_ones():
    ctrl, solver = _controller()
    for t in np.arange(12.0, 26.0, STEP_S):
        ctrl.update(t, _snap(t, *_on_plan(ctrl, t)), _pred(10.0 * (t // 10.0)))
    ctrl.change_supervision(ctrl.settings.replace(control_horizon_s=40.0, solve_ahead_s=0.0))
    for t in (26.0, 28.0, 30.0):
        st = ctrl.update(t, _snap(t, *_on_plan(ctrl, t)), _pred(10.0 * (t // 10.0)))
    assert ctrl.ahead_taken == 1 and len(solver.solves) == 2 and not st.fallback_active
    assert ctrl._next_solve_s == 70.0   # the new control horizon from the solve taken
    for t in np.arange(32.0, 70.0, STEP_S):   # and the lead of 0: nothing started ahead any more
        ctrl.update(t, _snap(t, *_on_plan(ctrl, t)), _pred(10.0 * (t // 10.0)))
    assert ctrl._ahead is None and len(solver.solves) == 2
    ctrl.close()


@pytest.mark.parametrize('length, stamp_s, ahead', [
    (N + 5, 20.0, True),    # from 30 s on (offset 5) it holds the horizon
    (N + 4, 20.0, False),   # one sample short of it
    (N + 20, 4.0, False),   # 26 s old at 30 s, over the 25 s limit (24 s at 28 s)
])
def test_a_prediction_that_does_not_cover_the_horizon_from_the_solves_time_leaves_the_solve_to_its_time(
        length, stamp_s, ahead):
    ctrl, solver = _controller()
    for t in np.arange(12.0, 24.0, STEP_S):
        ctrl.update(t, _snap(t, *_on_plan(ctrl, t)), _pred(10.0 * (t // 10.0)))
    pred = _pred(stamp_s, length=length)
    ctrl.update(24.0, _snap(24.0, *_on_plan(ctrl, 24.0)), pred)
    assert (ctrl._ahead is not None) == ahead
    ctrl.update(26.0, _snap(26.0, *_on_plan(ctrl, 26.0)), pred)
    ctrl.update(28.0, _snap(28.0, *_on_plan(ctrl, 28.0)), pred)
    assert (ctrl._ahead is not None) == ahead and not ctrl.status().fallback_active
    temp, soc = _on_plan(ctrl, 30.0)
    ctrl.update(30.0, _snap(30.0, temp + 1.0, soc), _pred(30.0))   # 1 K off: within the 1.5 K threshold
    assert len(solver.solves) == 2 and ctrl.ahead_taken == (1 if ahead else 0)
    x0_want = [temp - ROUTE.ambient_degc, soc] if ahead else [temp + 1.0 - ROUTE.ambient_degc, soc]
    np.testing.assert_allclose(solver.solves[1][0], x0_want)
    ctrl.close()


def test_a_solver_without_a_warm_state_solves_at_the_time_and_a_negative_lead_is_refused():
    class Plain:   # a solver that cannot hand back its warm state (pmp)
        rating = None

        def __init__(self):
            self.inner = PlanSolver()

        def __getattr__(self, name):
            if name in ('warm_state', 'restore_warm_state'):
                raise AttributeError(name)
            return getattr(self.inner, name)
    solver = Plain()
    ctrl = OptimalController(S, solver=solver)
    for t in np.arange(10.0, 30.0, STEP_S):
        ctrl.update(t, _snap(t) if ctrl._plan is None else _snap(t, *_on_plan(ctrl, t)), _pred(10.0 * (t // 10.0)))
    assert ctrl._ahead is None and len(solver.inner.solves) == 1
    with pytest.raises(SettingsError, match='solve_ahead_s'):
        S.replace(solve_ahead_s=-1.0)
