"""
The receding-horizon controller and its rule-based fallback.

aux_controller.receding_horizon and aux_controller.baselines: falling back on a failed, slow or stale solve and on a bad
state, recovering, and the plan ahead that the commands follow.
"""
from __future__ import annotations

import pytest

from aux_common.interfaces import PlantSnapshot, Prediction
from aux_controller.baselines import RuleBasedController
from aux_controller.guard import clip_command
from aux_controller.model import ControlModelParams, f2
from aux_controller.nlp import NlpSolver
from aux_controller.receding_horizon import FaultInjection, OptimalController
from aux_controller.scenarios import route_profile
from aux_controller.settings import ControllerSettings

P = ControlModelParams()
S = ControllerSettings().replace(terminal='exact', solver_tolerance=1e-6, coolant_margin_k=0.0)
S120 = ControllerSettings().replace(horizon_s=120.0, control_horizon_s=20.0)   # the tests' problem: 120 s ahead


@pytest.fixture(scope='module')
def solver_120():
    """
    One prepared NLP solver of S120's problem for the controllers below.

    Each costs 1-2 s to build; OptimalController resets it, so each controller starts cold as with a
    solver of its own.
    """
    solver = NlpSolver(S120, P)
    solver.prepare()
    return solver


def _controller(s, solver, fault=None):
    """
    OptimalController(s, P, fault) on the shared solver.

    Only the supervision and the guard may differ from S120 (the NLP is built from the problem and the solver options).
    """
    assert (s.problem, s.solver) == (S120.problem, S120.solver)
    return OptimalController(s, P, fault=fault, solver=solver)


def _snap(t, temp=85.0, soc=0.55):
    return PlantSnapshot(t, temp, soc, 25.0, 1200.0)


def test_fallback_on_fault_and_recovery(solver_120):
    s = ControllerSettings().replace(horizon_s=120.0, control_horizon_s=20.0)
    route = route_profile(400.0, 1.0, seed=3)
    ctrl = _controller(s, solver_120, fault=FaultInjection('fail', from_s=20.0, until_s=33.0))
    modes, solves = {}, {}
    for t in range(0, 80):
        n = len(ctrl.solve_times_s)
        st = ctrl.update(float(t), _snap(t), Prediction(float(t), route.window(t, s.problem.n_steps)))
        modes[t] = (ctrl.command_at(float(t), _snap(t)).mode, st.fallback_active, st.fallback_reason)
        solves[t] = len(ctrl.solve_times_s) > n
    assert modes[0][0] == 'optimal'
    assert modes[20][0] == 'fallback' and 'fault injected' in modes[20][2]
    assert modes[32][0] == 'fallback'
    # a failed solve is retried at every step, so optimal control is back at the first step after the
    # fault (33 s), not a control horizon (20 s) after the last failed solve
    assert all(solves[t] for t in range(20, 34))
    assert modes[33][0] == 'optimal' and not modes[33][1]
    assert not any(solves[t] for t in range(34, 53)) and solves[53]   # then every tc again


def test_fallback_on_slow_stale_and_bad_state(solver_120):
    s = ControllerSettings().replace(horizon_s=120.0, control_horizon_s=20.0, time_budget_s=0.5,
                                     prediction_max_age_s=5.0)
    route = route_profile(400.0, 1.0, seed=3)
    ctrl = _controller(s, solver_120, fault=FaultInjection('slow', from_s=0.0, until_s=1.0, delay_s=5.0))
    st = ctrl.update(0.0, _snap(0), Prediction(0.0, route.window(0, s.problem.n_steps)))
    assert st.fallback_active and 'late' in st.fallback_reason
    rb = RuleBasedController(s, P).command_at(0.0, _snap(0))
    cmd = ctrl.command_at(0.0, _snap(0))
    assert (cmd.pump_speed, cmd.fan_speed, cmd.generator_power) == (rb.pump_speed, rb.fan_speed, rb.generator_power)
    st = ctrl.update(20.0, _snap(20), Prediction(20.0, route.window(20, s.problem.n_steps)))
    assert not st.fallback_active
    st = ctrl.update(21.0, _snap(21), Prediction(0.0, route.window(0, s.problem.n_steps)))
    assert st.fallback_active and 'stale' in st.fallback_reason
    st = ctrl.update(22.0, _snap(22), None)
    assert st.fallback_active and 'no prediction' in st.fallback_reason
    st = ctrl.update(23.0, _snap(23, temp=float('nan')), Prediction(23.0, route.window(23, s.problem.n_steps)))
    assert st.fallback_active and 'state outside' in st.fallback_reason
    st = ctrl.update(24.0, _snap(24), Prediction(24.0, route.window(24, s.problem.n_steps)))
    assert not st.fallback_active   # back as soon as the inputs are good and the solve succeeds


def test_a_late_solve_backs_off_instead_of_solving_at_every_step(solver_120):
    """
    Solves late (a delay injected) from 0 to 60 s: retried 1, 2, 4, 8 steps later, then every control horizon.

    Not at every step as before (60 solves); the fallback's commands meanwhile; the first solve on time after
    the fault is optimal control again and resets the back-off.
    """
    s = ControllerSettings().replace(horizon_s=120.0, control_horizon_s=20.0, time_budget_s=0.5)
    route = route_profile(400.0, 1.0, seed=3)
    ctrl = _controller(s, solver_120, fault=FaultInjection('slow', from_s=0.0, until_s=60.0, delay_s=5.0))
    solved, modes = [], {}
    for t in range(0, 120):
        n = len(ctrl.solve_times_s)
        st = ctrl.update(float(t), _snap(t), Prediction(float(t), route.window(t, s.problem.n_steps)))
        if len(ctrl.solve_times_s) > n:
            solved.append(t)
        modes[t] = (ctrl.command_at(float(t), _snap(t)).mode, st.fallback_active)
    # late at 0, 1, 3, 7, 15, 31 (16 s after), then a control horizon apart: 51; on time at 71, then every tc
    assert solved == [0, 1, 3, 7, 15, 31, 51, 71, 91, 111]
    assert all(modes[t] == ('fallback', True) for t in range(0, 71))
    assert all(modes[t] == ('optimal', False) for t in range(71, 120))


def test_plan_ahead_is_the_plan_the_commands_follow(solver_120):
    s = ControllerSettings().replace(horizon_s=120.0, control_horizon_s=20.0, guard_band_k=0.0, time_budget_s=30.0)
    route = route_profile(400.0, 1.0, seed=3)
    ctrl = _controller(s, solver_120)
    assert ctrl.plan_ahead(0.0, 5) == []                   # no plan yet
    ctrl.update(0.0, _snap(0), Prediction(0.0, route.window(0, s.problem.n_steps)))
    ahead = ctrl.plan_ahead(3.0, 5)
    assert len(ahead) == 5
    # The solver's own plan (stage k holds from the solve's time + k step_s), clipped into the input bounds: not
    # command_at, which shares plan_ahead's index, so a shifted index would pass that comparison.
    plan = ctrl.last_result.u
    assert ahead == [clip_command(plan[k], s) for k in range(3, 8)]
    assert len({tuple(u) for u in plan[3:9]}) > 1   # the plan changes from stage to stage: a shift shows
    for i, u in enumerate(ahead):
        c = ctrl.command_at(3.0 + i, _snap(3 + i))
        assert u == (c.pump_speed, c.fan_speed, c.generator_power)
    assert len(ctrl.plan_ahead(117.0, 10)) == 3          # cut at the plan's end


def test_rule_based_holds_soc_set_point():
    rb = RuleBasedController(S, P)
    cmd = rb.command_at(0.0, _snap(0, temp=90.0, soc=0.55))
    assert f2(cmd.pump_speed, cmd.fan_speed, cmd.generator_power, 1200.0, P) == pytest.approx(0.0, abs=1e-12)
    assert rb.command_at(0.0, _snap(0, temp=70.0)).fan_speed == S.problem.fan_min
    assert rb.command_at(0.0, _snap(0, temp=99.0)).fan_speed == 1.0


def test_change_supervision_is_part_of_every_controller_kind(solver_120):
    """The node calls change_supervision on whatever the factory built (no hasattr)."""
    from aux_controller.baselines import TraditionalController
    from aux_controller.clairvoyant import ClairvoyantController
    faster = S120.replace(time_budget_s=0.25, prediction_max_age_s=15.0)
    oc = _controller(S120, solver_120)
    oc.change_supervision(faster)
    assert oc.settings.supervision.time_budget_s == 0.25 and oc.guard.settings is faster
    with pytest.raises(ValueError, match='only the supervision'):
        oc.change_supervision(S120.replace(soc_min=0.3))
    rb = RuleBasedController(S120, P)
    rb.change_supervision(faster)
    assert rb.settings is faster
    with pytest.raises(ValueError, match='only the supervision'):
        rb.change_supervision(S120.replace(pump_min=0.3))
    tr = TraditionalController(S120, P)
    tr.change_supervision(faster)
    assert tr.command_at(0.0, _snap(0)) is None              # still commands nothing
    cv = ClairvoyantController(route_profile(240.0, 1.0), S120, P)
    with pytest.raises(NotImplementedError, match='clairvoyant'):
        cv.change_supervision(faster)
