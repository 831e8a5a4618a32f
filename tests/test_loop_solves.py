"""
bench/loop_solves.py: how the closed loop's solves are classed and counted (doc/controller.md, section 5).

Hand-made solve logs for the classes and the sums; one short closed loop on koblenz_trier for the
recording itself (every solve seen once, its last attempt the one the controller reported).
"""
from __future__ import annotations

import pytest
from support.bench_scripts import load

from aux_controller.settings import ControllerSettings, default_config_path

loop_solves = load('loop_solves')


def _statuses(n, solves):
    """Per-step statuses of n steps; solves: {step: (success, solve time [s])}."""
    out = []
    for k in range(n):
        if k in solves:
            ok, wall = solves[k]
            out.append({'solved': True, 'success': ok, 'solve_time_s': wall})
        else:
            out.append({'solved': False, 'success': True, 'solve_time_s': 0.0})
    return out


def test_solves_are_classed_by_why_they_ran():
    # 1 s steps, control horizon 100 s, budget 30 s
    solves = {0: (True, 0.1), 100: (True, 0.1), 130: (True, 0.1), 230: (True, 0.1), 250: (False, 0.1),
              251: (True, 40.0), 253: (True, 0.1), 353: (True, 0.1)}
    kinds = loop_solves.classify(_statuses(400, solves), 1.0, 100.0, 30.0)
    assert kinds == ['first', 'scheduled', 'early', 'scheduled', 'early', 'retry', 'retry', 'scheduled']


def test_the_classes_follow_the_step():
    # 2 s steps: step 50 is 100 s after step 0, step 60 20 s after step 50
    kinds = loop_solves.classify(_statuses(70, {0: (True, 0.1), 50: (True, 0.1), 60: (True, 0.1)}), 2.0, 100.0, 30.0)
    assert kinds == ['first', 'scheduled', 'early']


def _attempt(iterations, hard=True, warm=True, success=True, backend='fatrop', wall_s=0.01):
    return {'hard': hard, 'warm': warm, 'backend': backend, 'iterations': iterations, 'success': success,
            'wall_s': wall_s}


def test_solve_figures_sum_every_attempt():
    calls = [[_attempt(28, warm=False)],                                   # first, cold
             [_attempt(10)],                                               # scheduled, hard
             [_attempt(60, success=False), _attempt(15, hard=False)],      # early: hard fails, soft warm solves
             [_attempt(8, hard=False, success=False), _attempt(40, hard=False, warm=False)],   # soft: cold restart
             [_attempt(12)]]
    kinds = ['first', 'scheduled', 'early', 'scheduled', 'early']
    f = loop_solves.solve_figures(calls, kinds)
    assert f['solves'] == 5
    assert f['iterations_all_attempts_total'] == 28 + 10 + 75 + 48 + 12
    assert f['warm_solves_iterations']['total'] == 10 + 75 + 48 + 12
    assert f['warm_solves_iterations']['median'] == pytest.approx((48 + 12) / 2)
    assert f['warm_first_attempt_iterations']['total'] == 10 + 60 + 8 + 12
    assert (f['failed_solves'], f['failed_attempts'], f['cold_restarts']) == (0, 2, 1)
    assert (f['soft_attempts'], f['solves_ending_soft'], f['ipopt_attempts']) == (3, 2, 0)
    assert f['solve_wall_total_s'] == pytest.approx(0.07)
    assert f['by_kind']['scheduled']['iterations']['total'] == 58
    assert f['by_kind']['scheduled']['solved_hard_first_iterations']['total'] == 10
    assert f['by_kind']['early']['iterations']['total'] == 87
    assert f['by_kind']['early']['solved_hard_first_iterations']['total'] == 12
    assert f['by_kind']['retry']['iterations'] == {'n': 0}


def test_a_hard_failure_followed_by_a_cold_soft_start_is_no_cold_restart():
    f = loop_solves.solve_figures([[_attempt(60, success=False), _attempt(90, hard=False, warm=False)]], ['first'])
    assert f['cold_restarts'] == 0 and f['failed_attempts'] == 1 and f['failed_solves'] == 0


def test_the_solve_log_names_each_attempt():
    statuses = _statuses(5, {0: (True, 0.1), 3: (True, 0.1)})
    calls = [[_attempt(28, warm=False)], [_attempt(61, success=False), _attempt(15, hard=False, success=False),
                                          _attempt(30, hard=False, warm=False, backend='ipopt')]]
    assert loop_solves.solve_log(statuses, 2.0, ['first', 'early'], calls) == [
        [0.0, 'first', ['hc28']], [6.0, 'early', ['hw61!', 'sw15!', 'ic30']]]


def test_a_log_that_misses_solves_is_refused():
    with pytest.raises(ValueError, match='recorded solves'):
        loop_solves.solve_figures([[_attempt(10)]], ['first', 'scheduled'])


def test_bad_settings_change_gets_one_line(capsys):
    assert loop_solves.main(['--bag', 'bags/koblenz_trier', '--set', 'barrier_init']) == 2
    assert capsys.readouterr().err.strip() == "loop_solves: error: --set 'barrier_init': expected name=value"


@pytest.mark.slow
def test_every_solve_of_a_closed_loop_is_recorded_once(bundled_road):
    """The last recorded attempt of each solve is what the controller reported for it."""
    s = ControllerSettings.from_yaml(default_config_path())
    s = s.replace(horizon_s=120.0, control_horizon_s=30.0, time_budget_s=30.0)
    out = loop_solves.measure(bundled_road('koblenz_trier').slice(5700, 6000), s)
    solved = [st for st in out['_statuses'] if st['solved']]
    assert len(out['_calls']) == len(solved) == out['solves'] >= 10
    assert [c[-1]['iterations'] for c in out['_calls']] == [st['iterations'] for st in solved]
    assert [c[-1]['success'] for c in out['_calls']] == [st['success'] for st in solved]
    assert out['_kinds'][0] == 'first' and out['_kinds'].count('scheduled') >= 3
    assert out['iterations_all_attempts_total'] >= sum(st['iterations'] for st in solved)
