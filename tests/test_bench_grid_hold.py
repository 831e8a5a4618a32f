"""
bench/grid_hold.py's move blocking on a 3 s problem, by hand (the diagnostic of doc/controller.md 17).

Fuel injected in seconds 1 and 2, not in 3, the coolant held steady at the least pump and fan, the charge to end
where it starts (the exact terminal condition): free, the charge is all made in second 3. With u3 held over seconds
2-3 (blocks of 1 and 2 s) the generator cannot run in the free second alone: the held pair charges two seconds for
one paid, the first second one for one, so the plan leaves the first second off and holds over the pair the command
that makes the charge (about half the free plan's), paying for one second of it.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from support.bench_scripts import load

from aux_common.signals import ExternalSeries
from aux_controller import instances
from aux_controller.discretisation import Simulator
from aux_controller.model import ControlModelParams, f1
from aux_controller.problem import state_bounds
from aux_controller.settings import ControllerSettings

P = ControlModelParams()
S = ControllerSettings().replace(horizon_s=3.0, control_horizon_s=1.0, nlp_backend='ipopt', terminal='exact')
B = state_bounds(S, 20.0)


@pytest.fixture(scope='module')
def bench():
    return load('grid_hold')


@pytest.fixture(autouse=True)
def new_instances():
    instances.clear()
    yield
    instances.clear()


def data() -> ExternalSeries:
    v1 = -f1(B.x_mid[0], S.problem.pump_min, S.problem.fan_min, 0.0, 5e3, 20.0, P) / P.c1   # steady coolant
    return ExternalSeries(np.tile([v1, 5e3, 20.0, 3e3], (3, 1)), np.array([1.0, 1.0, 0.0]), 20.0)


def back_to_start(generator, u) -> float:
    """The generator command g for which model (1) ends the 3 s at the start's charge (pump and fan as in u)."""
    sim = Simulator(P, 1.0)
    v = data().v

    def end(g):
        return sim.rollout(B.x_mid, np.column_stack([u[:, 0], u[:, 1], generator(g)]), v)[-1, 1] - B.x_mid[1]
    return brentq(end, 0.0, 1.0, xtol=1e-12)


def test_a_held_generator_pays_for_its_fuelled_second(bench, monkeypatch):
    free = bench.HeldInputsSolver(S, P, state_constraints='hard').solve(B.x_mid, data())
    assert free.success and np.all(free.u[:2, 2] < 1e-3) and free.u[2, 2] > 0.5
    monkeypatch.setitem(bench.HOLD, 'inputs', (2,))
    monkeypatch.setitem(bench.HOLD, 'blocks', np.array([1, 2]))
    held = bench.HeldInputsSolver(S, P, state_constraints='hard').solve(B.x_mid, data())
    assert held.success
    assert held.u[1, 2] == held.u[2, 2]                       # held over the pair
    assert held.u[0, 2] < 1e-3                                # the first second's charge costs twice as much
    # the commands that bring the charge back to where it started, from model (1)'s own step (brentq)
    assert free.u[2, 2] == pytest.approx(back_to_start(lambda g: (0.0, 0.0, g), free.u), rel=1e-4)
    assert held.u[1, 2] == pytest.approx(back_to_start(lambda g: (0.0, g, g), held.u), rel=1e-4)
    assert held.cost_s == pytest.approx(held.u[1, 2], rel=1e-6) and free.cost_s < 1e-3
    assert held.x[-1, 1] == pytest.approx(free.x[-1, 1], abs=1e-4)
    np.testing.assert_allclose(held.u[:, :2], free.u[:, :2], atol=1e-4)   # pump and fan not held: as before
