"""
The receding-horizon controller's supervision with a stand-in solver (no NLP built, fast).

Which stage of the plan holds when, the re-solve when the measured state leaves the plan, the warm-start shift and the
prediction window handed to the solver, and the input checks: on a 2 s grid with a solve at t = 10 s, so an index
taken with the wrong step, origin or rounding shows.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from aux_common.interfaces import PlantSnapshot, Prediction
from aux_controller.guard import clip_command
from aux_controller.problem import OcpResult
from aux_controller.receding_horizon import OptimalController
from aux_controller.scenarios import route_profile
from aux_controller.settings import ControllerSettings

STEP_S = 2.0
S = ControllerSettings().replace(horizon_s=120.0, step_s=STEP_S, control_horizon_s=20.0, guard_band_k=0.0,
                                 time_budget_s=30.0)
N = S.problem.n_steps
ROUTE = route_profile(600.0, STEP_S, seed=3)
X1_PER_STAGE_K = 0.5        # the stand-in plan's coolant rise per stage
SOC_PER_STAGE = 0.004       # and its charge rise


class PlanSolver:
    """A stand-in solver with a known plan: every stage's command differs, the states climb linearly from x0."""

    rating = None

    def __init__(self):
        self.solves, self.shifts, self.resets = [], [], 0

    def reset(self):
        self.resets += 1

    def shift_warm_start(self, n_shift):
        self.shifts.append(n_shift)

    def solve_with_fallback(self, x0, data):
        self.solves.append((np.array(x0, dtype=float), data))
        n = len(data)
        k = np.arange(n) / n
        u = np.column_stack([0.2 + 0.6 * k, 0.1 + 0.5 * k, 0.9 - 0.8 * k])
        stages = np.arange(n + 1)
        x = np.column_stack([x0[0] + X1_PER_STAGE_K * stages, x0[1] + SOC_PER_STAGE * stages])
        return OcpResult(solver='stand-in', status='ok', success=True, iterations=1, solve_time_s=1e-3, step_s=STEP_S,
                         x=x, u=u, cost_s=0.0, objective=0.0, violation_s=0.0, max_violation={},
                         terminal_residual=np.zeros(2))


def _snap(t, temp=85.0, soc=0.55):
    return PlantSnapshot(t, temp, soc, 25.0, 1200.0)


def _solved_at_10():
    solver = PlanSolver()
    ctrl = OptimalController(S, solver=solver)
    st = ctrl.update(10.0, _snap(10.0), Prediction(10.0, ROUTE.window(5, N)))
    assert not st.fallback_active and len(solver.solves) == 1
    return ctrl, solver


def test_the_stage_in_force_counts_grid_steps_from_the_solve():
    ctrl, _ = _solved_at_10()
    plan = ctrl.last_result.u

    def stages(*ks):
        return [clip_command(plan[k], S) for k in ks]
    assert ctrl.plan_ahead(14.0, 3) == stages(2, 3, 4)      # (14 - 10) / 2 = stage 2
    assert ctrl.plan_ahead(15.9, 3) == stages(2, 3, 4)      # stage 2 holds over [14, 16)
    assert ctrl.plan_ahead(16.0, 1) == stages(3)
    assert ctrl.plan_ahead(9.0, 2) == stages(0, 1)         # before the solve: the plan's first stage
    assert ctrl.plan_ahead(14.0, 0) == [] and ctrl.plan_ahead(14.0, -1) == []
    assert ctrl.plan_ahead(10.0 + STEP_S * (N - 2), 5) == stages(N - 2, N - 1)   # cut at the plan's end
    c = ctrl.command_at(15.0, _snap(15.0))
    assert (c.pump_speed, c.fan_speed, c.generator_power) == stages(2)[0] and c.mode == 'optimal'
    c = ctrl.command_at(10.0 + STEP_S * N + 30.0, _snap(0.0))   # past the plan: its last stage held
    assert (c.pump_speed, c.fan_speed, c.generator_power) == stages(N - 1)[0]


def _planned(ctrl, t_s):
    """The coolant [degC] and charge the plan predicts at t_s (its stage rounded to the grid)."""
    k = int(round((t_s - 10.0) / STEP_S))
    x = ctrl.last_result.x[k]
    return x[0] + ROUTE.ambient_degc, x[1]


@pytest.mark.parametrize('d_temp, d_soc, resolves', [
    (0.0, 0.0, False), (1.4, 0.0, False), (-1.4, 0.0, False), (1.6, 0.0, True), (-1.6, 0.0, True),
    (0.0, 0.019, False), (0.0, -0.019, False), (0.0, 0.021, True), (0.0, -0.021, True)])
def test_a_state_off_the_plan_by_more_than_the_thresholds_is_solved_for_at_once(d_temp, d_soc, resolves):
    # Thresholds 1.5 K and 0.02 (the defaults); at t = 14 s, before the control horizon ends (30 s). The plan's
    # coolant climbs 0.5 K a stage, so a measurement compared with the wrong stage (or without the ambient) is off.
    assert (S.supervision.resolve_coolant_error_k, S.supervision.resolve_soc_error) == (1.5, 0.02)
    ctrl, solver = _solved_at_10()
    temp, soc = _planned(ctrl, 14.0)
    ctrl.update(14.0, _snap(14.0, temp + d_temp, soc + d_soc), Prediction(14.0, ROUTE.window(7, N)))
    assert len(solver.solves) == (2 if resolves else 1)
    if resolves:   # from the measurement, the warm start shifted by the two stages gone
        np.testing.assert_allclose(solver.solves[1][0], [temp + d_temp - ROUTE.ambient_degc, soc + d_soc])
        assert solver.shifts[-1] == 2


def test_on_the_plan_it_solves_again_only_when_the_control_horizon_has_passed():
    ctrl, solver = _solved_at_10()
    for t in np.arange(12.0, 30.0, STEP_S):
        ctrl.update(t, _snap(t, *_planned(ctrl, t)), Prediction(t, ROUTE.window(int(t / STEP_S), N)))
    assert len(solver.solves) == 1
    ctrl.update(30.0, _snap(30.0, *_planned(ctrl, 30.0)), Prediction(30.0, ROUTE.window(15, N)))
    assert len(solver.solves) == 2 and solver.shifts == [0, 10]    # (30 - 10) / 2 stages shifted


def test_the_solver_gets_the_prediction_from_now_on_and_the_state_against_its_ambient():
    # A prediction stamped 4 s before the solve: its window starts two stages in.
    solver = PlanSolver()
    ctrl = OptimalController(S, solver=solver)
    base = ROUTE.window(3, N + 10)
    ramp = np.arange(len(base), dtype=float)     # every sample distinct: a window from the wrong stage shows
    pred = Prediction(6.0, dataclasses.replace(base, v=base.v + ramp[:, None], delta=(ramp % 3 == 0).astype(float)))
    ctrl.update(10.0, _snap(10.0, 88.0, 0.6), pred)
    x0, data = solver.solves[0]
    want = pred.data.window(2, N)
    np.testing.assert_array_equal(data.v, want.v)
    np.testing.assert_array_equal(data.delta, want.delta)
    np.testing.assert_allclose(x0, [88.0 - want.ambient_degc, 0.6])


@pytest.mark.parametrize('temp, soc', [(math.nan, 0.5), (85.0, math.nan), (-5.0, 0.5), (121.0, 0.5), (85.0, -0.01),
                                       (85.0, 1.01), (math.inf, 0.5)])
def test_a_state_outside_the_models_range_falls_back_without_solving(temp, soc):
    solver = PlanSolver()
    ctrl = OptimalController(S, solver=solver)
    st = ctrl.update(10.0, _snap(10.0, temp, soc), Prediction(10.0, ROUTE.window(5, N)))
    assert st.fallback_active and 'state outside the model range' in st.fallback_reason
    assert solver.solves == []
    assert ctrl.command_at(10.0, _snap(10.0)).mode == 'fallback'


@pytest.mark.parametrize('stamp_s, stale', [(10.0 + STEP_S + 0.5, True), (10.0 + STEP_S, False), (11.0, False),
                                            (10.0 - S.supervision.prediction_max_age_s, False),
                                            (10.0 - S.supervision.prediction_max_age_s - 0.5, True)])
def test_a_prediction_from_further_ahead_than_a_step_or_older_than_the_limit_is_stale(stamp_s, stale):
    solver = PlanSolver()
    ctrl = OptimalController(S, solver=solver)
    st = ctrl.update(10.0, _snap(10.0), Prediction(stamp_s, ROUTE.window(5, N + 20)))
    assert st.fallback_active == stale and len(solver.solves) == (0 if stale else 1)
    if stale:
        assert 'stale prediction' in st.fallback_reason


@pytest.mark.parametrize('temp, soc', [(0.0, 0.5), (120.0, 0.5), (85.0, 0.0), (85.0, 1.0)])
def test_the_edges_of_the_models_range_are_in_it(temp, soc):
    solver = PlanSolver()
    ctrl = OptimalController(S, solver=solver)
    st = ctrl.update(10.0, _snap(10.0, temp, soc), Prediction(10.0, ROUTE.window(5, N)))
    assert not st.fallback_active and len(solver.solves) == 1


def test_a_stale_prediction_after_a_plan_hands_the_commands_to_the_fallback():
    # The plan in force is kept for later, but while the inputs are bad the rule-based fallback commands.
    ctrl, solver = _solved_at_10()
    old = Prediction(12.0 - S.supervision.prediction_max_age_s - 1.0, ROUTE.window(0, N + 20))
    st = ctrl.update(12.0, _snap(12.0), old)
    assert st.fallback_active and 'stale' in st.fallback_reason
    assert ctrl.command_at(12.0, _snap(12.0)).mode == 'fallback' and ctrl.plan_ahead(12.0, 3) == []
    st = ctrl.update(14.0, _snap(14.0), Prediction(14.0, ROUTE.window(7, N)))
    assert not st.fallback_active and len(solver.solves) == 2        # good inputs again: solved at once
    assert ctrl.command_at(14.0, _snap(14.0)).mode == 'optimal'


def _coasting(n=N):
    """The route's window with no fuel injected anywhere (free charging everywhere, if trusted)."""
    data = ROUTE.window(5, n)
    return dataclasses.replace(data, delta=np.zeros(len(data)))


@pytest.mark.parametrize('trusted_s, age_s, first', [
    (9.0, 0.0, 5),           # the steps starting at 10, 12, ... s are past 9 s
    (10.0, 0.0, 5),          # a step starting exactly at the trusted horizon is beyond it
    (0.0, 0.0, 0), (-5.0, 0.0, 0),
    (13.0, 4.0, 5),          # a prediction 4 s old: its trusted horizon counts from its stamp
    (math.inf, 0.0, N), (1e6, 0.0, N),
])
def test_beyond_the_trusted_horizon_the_solver_is_told_fuel_is_injected(trusted_s, age_s, first):
    solver = PlanSolver()
    ctrl = OptimalController(S, solver=solver)
    data = _coasting(N + 10)
    pred = Prediction(10.0 - age_s, data, trusted_horizon_s=trusted_s)
    ctrl.update(10.0, _snap(10.0), pred)
    got = solver.solves[0][1].delta
    assert len(got) == N
    np.testing.assert_array_equal(got, np.arange(N) >= first)
    assert not np.any(pred.data.delta)       # the prediction itself is left as it came


class TimedSolver(PlanSolver):
    """The stand-in plan with a given solve time, success and engine-speed rating, and a known cost."""

    def __init__(self, solve_time_s=1e-3, success=True, rating=None):
        super().__init__()
        self.solve_time_s, self.success, self.rating = solve_time_s, success, rating

    def solve_with_fallback(self, x0, data):
        r = super().solve_with_fallback(x0, data)
        return dataclasses.replace(r, solve_time_s=self.solve_time_s, success=self.success, cost_s=0.25,
                                   iterations=7, status='ok' if self.success else 'infeasible')


def _run_steps(ctrl, t_from, t_to):
    for t in np.arange(t_from, t_to, STEP_S):
        ctrl.update(t, _snap(t), Prediction(t, ROUTE.window(int(t / STEP_S), N)))


def test_a_late_solve_is_retried_after_one_two_four_steps_up_to_a_control_horizon_from_its_own_plan():
    # Budget 0.9 s, every solve 1 s: late. The retries back off 2, 4, 8, 16 s, then the control horizon (20 s).
    solver = TimedSolver(solve_time_s=1.0)
    ctrl = OptimalController(S.replace(time_budget_s=0.9), solver=solver)
    _run_steps(ctrl, 10.0, 82.0)
    assert len(solver.solves) == 7
    assert solver.shifts == [0, 1, 2, 4, 8, 10, 10]     # each late solve's plan is the next one's warm start
    assert solver.resets == 1                            # (the one of the constructor): nothing restarts cold
    st = ctrl.status()
    assert st.fallback_active and st.fallback_reason == 'solve late: 1000 ms > budget 900 ms'
    assert ctrl.command_at(80.0, _snap(80.0)).mode == 'fallback' and ctrl.plan_ahead(80.0, 2) == []
    # on time again: the plan is taken, and the next late solve is retried after one step, not after 2^6
    solver.solve_time_s = 1e-3
    _run_steps(ctrl, 82.0, 102.0)
    assert len(solver.solves) == 8 and not ctrl.status().fallback_active
    solver.solve_time_s = 1.0
    for t in (120.0, 122.0):                         # the control horizon ends at 120 s: late, retried at 122 s
        ctrl.update(t, _snap(t), Prediction(t, ROUTE.window(int(t / STEP_S), N)))
    assert len(solver.solves) == 10 and ctrl.solve_times_s[-3:] == [1e-3, 1.0, 1.0]


def test_a_failed_solve_restarts_cold_and_is_retried_at_the_next_step():
    solver = TimedSolver(success=False)
    ctrl = OptimalController(S, solver=solver)
    _run_steps(ctrl, 10.0, 16.0)
    assert len(solver.solves) == 3 and solver.resets == 1 + 3 and solver.shifts == [0, 0, 0]
    assert ctrl.status().fallback_reason == 'solve failed: infeasible' and ctrl.status().success is False
    solver.success = True
    _run_steps(ctrl, 16.0, 18.0)
    assert not ctrl.status().fallback_active and ctrl.command_at(16.0, _snap(16.0)).mode == 'optimal'


def test_injected_faults_act_from_their_start_up_to_but_not_at_their_end():
    from aux_controller.receding_horizon import FaultInjection
    solver = TimedSolver()
    ctrl = OptimalController(S, solver=solver, fault=FaultInjection('slow', from_s=10.0, until_s=12.0, delay_s=31.0))
    ctrl.update(10.0, _snap(10.0), Prediction(10.0, ROUTE.window(5, N)))
    st = ctrl.status()
    assert st.fallback_active and st.solve_time_s == pytest.approx(31.001) and ctrl.solve_times_s == [st.solve_time_s]
    ctrl.update(12.0, _snap(12.0), Prediction(12.0, ROUTE.window(6, N)))      # 12 s: the fault is over
    assert not ctrl.status().fallback_active and ctrl.status().solve_time_s == 1e-3
    solver = TimedSolver()
    ctrl = OptimalController(S, solver=solver, fault=FaultInjection('fail', from_s=10.0, until_s=12.0))
    st = ctrl.update(10.0, _snap(10.0), Prediction(10.0, ROUTE.window(5, N)))
    assert st.fallback_active and st.fallback_reason == 'solve failed: ok (fault injected: fail)'
    assert FaultInjection('slow', from_s=5.0).active(5.0) and not FaultInjection('slow', from_s=5.0).active(4.9)
    assert not FaultInjection('none').active(5.0)


def test_the_status_of_a_solve_carries_the_solvers_figures_and_the_cost_in_joules():
    solver = TimedSolver()
    ctrl = OptimalController(S, solver=solver)
    st = ctrl.update(10.0, _snap(10.0), Prediction(10.0, ROUTE.window(5, N)))
    assert (st.controller, st.solver, st.status, st.success, st.iterations, st.solve_time_s) == (
        'optimal', 'stand-in', 'ok', True, 7, 1e-3)
    assert st.predicted_cost_j == 0.25 * S.problem.generator_max_power_w and not st.fallback_active


def test_without_a_predicted_engine_speed_a_rated_generator_is_reported_bounded_at_cruise():
    data = ROUTE.window(5, N)
    note = (f' (no engine speed predicted: u3 bound {S.problem.generator_command_max:.3g}, the rating at cruise)')
    for rating, speed, status in ((object(), None, 'ok' + note), (None, None, 'ok'),
                                  (object(), np.full(len(data), 120.0), 'ok')):
        solver = TimedSolver(rating=rating)
        ctrl = OptimalController(S, solver=solver)
        st = ctrl.update(10.0, _snap(10.0), Prediction(10.0, dataclasses.replace(data, engine_speed_rad_per_s=speed)))
        assert st.status == status


def test_before_any_plan_and_without_a_prediction_the_fallback_commands():
    solver = TimedSolver()
    ctrl = OptimalController(S, solver=solver)
    st = ctrl.status()
    assert st.fallback_active and st.fallback_reason == 'no plan yet' and st.success is False
    assert st.solver == f'nlp/{S.solver.nlp_backend}' and st.controller == 'optimal'
    assert ctrl.command_at(0.0, _snap(0.0)).mode == 'fallback' and ctrl.plan_ahead(0.0, 3) == []
    st = ctrl.update(10.0, _snap(10.0), None)
    assert st.fallback_active and st.fallback_reason == 'no prediction' and solver.solves == []
    ctrl.update(12.0, _snap(12.0), Prediction(12.0, ROUTE.window(6, N)))
    assert not ctrl.status().fallback_active
    ctrl.reset()                                   # a reset forgets the plan and solves at the next call
    assert ctrl.status().fallback_reason == 'no plan yet' and ctrl.plan_ahead(12.0, 1) == []
    ctrl.update(14.0, _snap(14.0), Prediction(14.0, ROUTE.window(7, N)))
    assert len(solver.solves) == 2 and solver.shifts == [0, 0] and solver.resets == 2


@pytest.mark.parametrize('age_s, offset', [(0.0, 0), (0.4, 0), (-1.0, 0), (1.0, 1), (2.6, 3)])
def test_on_a_one_second_grid_the_prediction_window_starts_at_the_nearest_step_from_now(age_s, offset):
    s1 = S.replace(step_s=1.0, horizon_s=60.0)
    solver = TimedSolver()
    ctrl = OptimalController(s1, solver=solver)
    base = ROUTE.window(0, 80)
    ramp = np.arange(len(base), dtype=float)
    pred = Prediction(10.0 - age_s, dataclasses.replace(base, v=base.v + ramp[:, None]))
    ctrl.update(10.0, _snap(10.0), pred)
    np.testing.assert_array_equal(solver.solves[0][1].v, pred.data.window(offset, s1.problem.n_steps).v)


def test_past_the_trusted_horizon_the_braking_engine_speed_and_route_end_are_handed_on_unchanged():
    data = _coasting(N)
    n = len(data)
    full = dataclasses.replace(data, braking_w=np.linspace(0.0, 5e4, n), engine_speed_rad_per_s=np.linspace(80, 200, n),
                               end_step=N - 4)
    solver = PlanSolver()
    ctrl = OptimalController(S, solver=solver)
    ctrl.update(10.0, _snap(10.0), Prediction(10.0, full, trusted_horizon_s=20.0))
    got = solver.solves[0][1]
    np.testing.assert_array_equal(got.delta, np.arange(N) >= 10)
    np.testing.assert_array_equal(got.braking_w, full.braking_w)
    np.testing.assert_array_equal(got.engine_speed_rad_per_s, full.engine_speed_rad_per_s)
    assert got.end_step == N - 4


def test_a_state_off_the_plan_at_the_instant_of_the_solve_is_solved_for_again():
    ctrl, solver = _solved_at_10()
    temp, soc = _planned(ctrl, 10.0)
    ctrl.update(10.0, _snap(10.0, temp + 3.0, soc), Prediction(10.0, ROUTE.window(5, N)))
    assert len(solver.solves) == 2


def test_without_a_solver_given_the_settings_method_builds_one_and_every_part_takes_the_settings_and_constants():
    from aux_controller.model import ControlModelParams
    from aux_controller.nlp import NlpSolver
    from aux_controller.pmp import PmpSolver
    params = dataclasses.replace(ControlModelParams(), c1=1.1 * ControlModelParams().c1)
    small = S.replace(horizon_s=8.0, control_horizon_s=4.0)          # 4 stages: the solvers build in a moment
    for method, kind, name in (('nlp', NlpSolver, f'nlp/{small.solver.nlp_backend}'), ('pmp', PmpSolver, 'pmp')):
        s = small.replace(solver=method)
        ctrl = OptimalController(s, params)
        assert type(ctrl.solver) is kind and ctrl.solver.settings is s and ctrl.solver.params is params
        assert ctrl.fallback.settings is s and ctrl.fallback.params is params
        assert ctrl.guard.settings is s and ctrl.guard.params is params
        assert ctrl.status().solver == name and ctrl.params is params
    default = OptimalController(small.replace(solver='pmp'))
    assert default.params == ControlModelParams() and default.solver.params == ControlModelParams()


class BareSolver:
    """A stand-in solver with nothing but the three calls the controller makes (no ``rating``)."""

    def __init__(self):
        self._plan = PlanSolver()

    def reset(self):
        self._plan.reset()

    def shift_warm_start(self, n_shift):
        self._plan.shift_warm_start(n_shift)

    def solve_with_fallback(self, x0, data):
        return self._plan.solve_with_fallback(x0, data)


def test_a_solver_without_a_rating_solves_without_the_note():
    ctrl = OptimalController(S, solver=BareSolver())
    st = ctrl.update(10.0, _snap(10.0), Prediction(10.0, ROUTE.window(5, N)))
    assert st.status == 'ok' and not st.fallback_active
