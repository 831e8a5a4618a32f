"""
The route's end inside the horizon (``ExternalSeries.end_step``): the state bounds past it are free in effect.

The case is saved from the oracle closed loop on the sodertalje_norrkoping drive with the unannounced stop
(``test/data/stop_route_end.npz``: the start, the external variables with the last sample held past the
route's end at sample 34, the soft problem's warm start): before the change its soft solve took 411
fatrop iterations for a plan 161 s outside the bounds, all of them past the end, where the engine heat is 0
and the coolant cannot be held; doc/controller.md, section 6.
"""
from __future__ import annotations

import pathlib

import numpy as np
import pytest

from aux_common.signals import ExternalSeries
from aux_controller.factory import apply_electrical, fitted_model, load_settings
from aux_controller.nlp import NlpSolver
from aux_controller.problem import state_bounds

CASE = np.load(pathlib.Path(__file__).parent / 'data' / 'stop_route_end.npz')
END = int(CASE['end_step'])


def _data(end_step=END) -> ExternalSeries:
    return ExternalSeries(CASE['v'], CASE['delta'], float(CASE['ambient_degc']), CASE['braking_w'],
                          CASE['engine_speed_rad_per_s'], end_step)


@pytest.fixture(scope='module')
def loop_settings():
    """The closed loop's settings and model: the default controller config on its electrical variant, 1 s grid."""
    base = load_settings().replace(grid='uniform')   # the saved warm start is the 1 s grid's (600 stages)
    return apply_electrical(base, fitted_model(), base.problem.electrical)


def test_a_window_past_the_end_of_a_route_marks_its_end():
    data = ExternalSeries(np.ones((10, 4)), np.zeros(10), 20.0)
    assert data.window(4, 6).end_step is None                  # inside the series
    assert data.window(4, 8).end_step is None                  # held, but nobody said the route ends here
    w = data.window(4, 8, pad_delta=1.0)
    assert w.end_step == 6 and list(w.delta) == [0.0] * 6 + [1.0] * 2
    assert w.window(2, 8).end_step == 4                         # a window of a window keeps the end
    assert w.window(0, 5).end_step is None
    assert data.window(12, 3, pad_delta=1.0).end_step == 0     # all past the end


def test_past_the_route_end_the_soft_problem_converges_in_few_iterations(loop_settings):
    settings, params = loop_settings
    solver = NlpSolver(settings, params, state_constraints='soft', warm_instance=False)
    data = _data()
    r = solver.solve(CASE['x0'], data, guess=CASE['warm'])
    assert r.success, (r.status, r.iterations)
    assert r.iterations <= 150            # 411 before (bounds held over the padded tail), 69 measured
    bounds = state_bounds(settings, data.ambient_degc)
    x = r.x[:END + 1]
    assert r.violation_s == 0.0
    assert np.all(x[:, 0] >= bounds.x1_min - 1e-3) and np.all(x[:, 0] <= bounds.x1_max + 1e-3)
    assert np.all(x[:, 1] >= bounds.x2_min - 1e-4) and np.all(x[:, 1] <= bounds.x2_max + 1e-4)
    # past the end the coolant falls below the lower bound (no engine heat): free there, not held
    assert r.x[-1, 0] < bounds.x1_min - 5.0


@pytest.mark.slow
def test_past_the_route_end_the_hard_problem_has_a_solution(loop_settings):
    """
    From cold the hard attempt stops at its short limit, the soft plan stays inside the bounds up to the end.

    So the next solve (warm from it) is the hard problem again, and solves it: before, the plan left the
    bounds past the end and the hard problem was skipped.
    """
    settings, params = loop_settings
    solver = NlpSolver(settings, params)
    r = solver.solve_with_fallback(CASE['x0'], _data())
    assert r.success and r.violation_s == 0.0, (r.solver, r.status)
    r = solver.solve_with_fallback(CASE['x0'], _data())
    assert r.success and 'soft' not in r.solver and solver.hard_skipped == 0, (r.solver, r.status)
    assert r.violation_s == 0.0 and r.iterations <= settings.solver.warm_max_iterations


def test_without_the_end_the_bounds_hold_over_the_whole_horizon(loop_settings):
    """The same case with no end marked: the bounds are held past sample 34 as before (the plan leaves them)."""
    settings, params = loop_settings
    solver = NlpSolver(settings, params, state_constraints='soft', warm_instance=False)
    lbx, ubx, lbg, ubg = solver._bounds(state_bounds(settings, 20.0), CASE['x0'])
    lbx_end, _, lbg_end, _ = solver._bounds(state_bounds(settings, 20.0), CASE['x0'],
                                            past_end=solver.grid.nodes > END)
    rows = solver._g_kind == 'x1_lo'
    assert np.all(lbg[rows] == lbg[rows][0])
    assert np.all(lbg_end[rows][:END + 1] == lbg[rows][:END + 1]) and np.all(lbg_end[rows][END + 1:] < lbg[rows][0])
    assert np.array_equal(np.isinf(lbx), np.isinf(lbx_end)) and np.array_equal(np.isinf(lbg), np.isinf(lbg_end))
