"""
The controller's use of the prediction's trusted horizon: beyond it delta counts as fuel injected.

Hand-made case: 120 s ahead, fuel injected for 60 s, then a free (delta = 0) minute. Trusted for
60 s, the controller must plan exactly as with fuel injected all the way; fully trusted, it banks on
the free minute and plans a lower cost.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from aux_common.interfaces import PlantSnapshot, Prediction
from aux_common.signals import ExternalSeries
from aux_controller.model import ControlModelParams
from aux_controller.nlp import NlpSolver
from aux_controller.receding_horizon import distrust_beyond, OptimalController
from aux_controller.settings import ControllerSettings

P = ControlModelParams()
S120 = ControllerSettings().replace(horizon_s=120.0, control_horizon_s=20.0)


def _series(free_from_step=60, n=120):
    v = np.tile([90e3, 30e3, 22.0, 1200.0], (n, 1))
    v[free_from_step:, 0], v[free_from_step:, 1] = 150e3, 2e3      # retarder heat on the descent
    delta = np.ones(n)
    delta[free_from_step:] = 0.0
    return ExternalSeries(v, delta, 25.0)


def test_distrust_beyond_by_hand():
    data = _series()
    assert distrust_beyond(data, math.inf, 1.0) is data
    assert distrust_beyond(data, 500.0, 1.0) is data
    out = distrust_beyond(data, 90.0, 1.0)
    assert np.array_equal(out.delta[:60], np.ones(60)) and np.array_equal(out.delta[60:90], np.zeros(30))
    assert np.all(out.delta[90:] == 1.0) and np.array_equal(out.v, data.v)
    assert np.all(distrust_beyond(data, 0.0, 1.0).delta == 1.0)
    # 2 s steps: a step starting at or past 61 s (steps 31.. start at 62 s) is distrusted
    assert distrust_beyond(_series(30, 60), 61.0, 2.0).delta.tolist() == [1.0] * 30 + [0.0] + [1.0] * 29


@pytest.fixture(scope='module')
def solver():
    s = NlpSolver(S120, P)
    s.prepare()
    return s


def _plan(solver, data, trusted_s):
    ctrl = OptimalController(S120, P, solver=solver)
    st = ctrl.update(0.0, PlantSnapshot(0.0, 85.0, 0.55, 25.0, 1200.0),
                     Prediction(0.0, data, 'map', 1.0, trusted_s))
    assert st.success and not st.fallback_active
    return ctrl.last_result


def test_beyond_the_trusted_horizon_nothing_is_free(solver):
    free = _series()
    injected = ExternalSeries(free.v, np.ones(len(free)), free.ambient_degc)
    trusted = _plan(solver, free, math.inf)
    short = _plan(solver, free, 60.0)
    all_fuel = _plan(solver, injected, math.inf)
    assert np.allclose(short.u, all_fuel.u, atol=1e-6) and short.cost_s == pytest.approx(all_fuel.cost_s, rel=1e-6)
    # trusting the free minute, the generator waits for it: a lower cost than with fuel everywhere
    assert trusted.cost_s < 0.9 * all_fuel.cost_s
    assert np.mean(trusted.u[60:, 2]) > np.mean(trusted.u[:60, 2])
