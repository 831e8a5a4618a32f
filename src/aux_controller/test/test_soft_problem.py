"""
The soft problem where the bounds cannot be held: a start saved from the oracle loop in the jam.

``test/data/jam_soft.npz``: sodertalje_norrkoping_jam at about 2130 s, creeping at 6 km/h with fuel injected
and 12-14 kW into the coolant, coolant 80.5 degC and SOC 0.265; the coolant falls below its lower bound
within the horizon whatever the commands. With fatrop's barrier starting at 1e-3 (the hard problem's
``barrier_init``) the warm soft solve ended in a failed restoration phase after 32 iterations and the cold
one had not finished after 150 s (load 8-9); with ``soft_barrier_init`` 0.1 they take 347 and 380
iterations; doc/controller.md, section 5.
"""
from __future__ import annotations

import pathlib

import numpy as np
import pytest

from aux_common.signals import ExternalSeries
from aux_controller.factory import apply_electrical, fitted_model, load_settings
from aux_controller.nlp import NlpSolver
from aux_controller.problem import state_bounds

CASE = np.load(pathlib.Path(__file__).parent / 'data' / 'jam_soft.npz')
DATA = ExternalSeries(CASE['v'], CASE['delta'], float(CASE['ambient_degc']), CASE['braking_w'],
                      CASE['engine_speed_rad_per_s'])


def _loop_settings(**changes):
    base = load_settings().replace(grid='uniform')   # the saved warm start is the 1 s grid's (600 stages)
    settings, params = apply_electrical(base, fitted_model(), base.problem.electrical)
    return (settings.replace(**changes) if changes else settings), params


def _check_plan(r, settings, states=True):
    """
    Inside the input bounds.

    ``states``: the violation is the coolant below its bound, never above it or the SOC's (with the pump's
    floor at full speed the pump alone takes more than the generator gives at idle: the SOC falls too).
    """
    assert r.success, (r.status, r.iterations)
    p = settings.problem
    assert np.all(r.u[:, 0] >= p.pump_min - 1e-6) and np.all(r.u[:, 0] <= 1.0 + 1e-6)
    assert np.all(r.u[:, 1] >= p.fan_min - 1e-6) and np.all(r.u[:, 2] >= -1e-6)
    if not states:
        return
    bounds = state_bounds(settings, DATA.ambient_degc)
    assert np.all(r.x[:, 0] <= bounds.x1_max + 1e-3)
    assert np.all(r.x[:, 1] >= bounds.x2_min - 1e-3)
    assert r.violation_s > 0 and r.x[-1, 0] < bounds.x1_min   # it cannot be held: reported, not infeasible
    assert np.all(r.u[-300:, 0] <= p.pump_min + 0.02)          # cooling as little as it can while too cold


def test_the_jam_soft_problem_converges_from_the_loops_warm_start():
    settings, params = _loop_settings()
    r = NlpSolver(settings, params, state_constraints='soft', warm_instance=False).solve(CASE['x0'], DATA,
                                                                                         guess=CASE['warm'])
    assert r.iterations <= 450   # failed after 32 (restoration) before; 347 measured
    _check_plan(r, settings)


@pytest.mark.slow
@pytest.mark.parametrize('floor', [0.0, 0.3, pytest.param(1.0, marks=pytest.mark.xfail(
    strict=True, reason='the pump at full speed with the SOC falling as well: 1000 iterations, not converged '
    '(measured; doc/controller.md, section 5)'))])
def test_the_jam_soft_problem_converges_from_cold_with_any_pump_floor(floor):
    settings, params = _loop_settings(pump_floor_min=floor)
    r = NlpSolver(settings, params, state_constraints='soft', warm_instance=False).solve(CASE['x0'], DATA)
    assert r.iterations <= 600   # unfinished after 150 s before (the loop's floor); 380 measured
    _check_plan(r, settings, states=floor < 1.0)
