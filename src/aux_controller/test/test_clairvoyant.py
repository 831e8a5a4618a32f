"""
The clairvoyant bound (aux_controller.clairvoyant) against hand-computed optima.

A buffer-only case: pump and fan draw nothing from the buffer (c10 = c11 = 0) and it has no losses
(c7 = 0), so f2 = c8 u3 - c9 v4 is linear and the coolant costs nothing to hold. The whole-route cost
with the ledger's SOC correction is then paid generation + (x2(0) - x2(N)) / c8
= (load energy) - (free generation) in generator-seconds, whatever the plan does while fuel is
injected; the optimum takes all the free generation the SOC limit and the free power allow.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aux_common.interfaces import PlantSnapshot
from aux_common.signals import ExternalSeries
from aux_controller.clairvoyant import ClairvoyantController, coarsen
from aux_controller.model import ControlModelParams
from aux_controller.settings import ControllerSettings

P = dataclasses.replace(ControlModelParams(), c7=0.0, c10=0.0, c11=0.0)   # c8 = 1/360 per s (10 kW, 1 kWh)
S = ControllerSettings()   # 10 kW generator, efficiency 0.7, SOC limits 0.2..0.9
LOAD_W = 1000.0            # v4: c9 v4 = 1/3600 per s
HEAT_W = 20e3              # v1 (the coolant needs some cooling, which costs nothing here)
AMBIENT_DEGC = 20.0


def _road(free_s: int, paid_s: int, braking_w: float) -> ExternalSeries:
    n = free_s + paid_s
    v = np.tile([HEAT_W, 0.0, 20.0, LOAD_W], (n, 1))
    delta = np.r_[np.zeros(free_s), np.ones(paid_s)]
    return ExternalSeries(v, delta, AMBIENT_DEGC, np.full(n, braking_w))


def _bound_s(road: ExternalSeries, free_energy: str) -> dict:
    s = S.replace(free_energy=free_energy)
    ctrl = ClairvoyantController(road, s, P)
    ctrl.update(0.0, PlantSnapshot(0.0, 85.0, 0.55, AMBIENT_DEGC, LOAD_W), None)
    b = ctrl.bound
    assert b is not None, 'the whole-route solve failed'
    to_s = 3.6e6 * s.problem.generator_efficiency / s.problem.generator_max_power_w
    return {'cost_s': b['energy_from_engine_soc_corrected_kwh'] * to_s, 'soc_max': float(ctrl.result.x[:, 1].max()),
            'violation_s': b['violation_s'], 'u3': ctrl.result.u[:, 2]}


@pytest.mark.parametrize('free_energy, expected_s', [
    ('paper', 36.0 - 60.0),      # load 360 s x 1/10 = 36 s; all 60 s of free stretch at u3 = 1
    ('braking', 36.0 - 30.0),    # free only up to the braking power, u3 = 0.5: 30 s
])
def test_free_generation_taken_when_the_soc_limit_does_not_bind(free_energy, expected_s):
    # paper: SOC 0.55 + 60 (1/360 - 1/3600) = 0.70 after the free stretch, 0.617 at the end
    braking_w = 0.5 * S.problem.generator_max_power_w / S.problem.generator_efficiency
    r = _bound_s(_road(60, 300, braking_w), free_energy)
    assert r['cost_s'] == pytest.approx(expected_s, abs=0.05)
    assert r['violation_s'] == 0.0


def test_soc_limit_caps_the_free_generation():
    """
    200 s free: the buffer reaches soc_max (0.9, no margin) and holds it.

    Free generation 0.35 x 360 + 200 / 10 = 146 s, load 500 / 10 = 50 s: cost -96 s. (The SOC at the end is not
    unique: generation while fuel is injected costs what it is credited.) Without the limit it would be 50 - 200.
    """
    r = _bound_s(_road(200, 300, 1e9), 'paper')
    assert r['cost_s'] == pytest.approx(50.0 - 146.0, abs=0.05)
    assert r['violation_s'] == 0.0
    assert r['soc_max'] <= S.problem.soc_max + 1e-6


def test_coarsen_keeps_the_braking_power_and_the_fuel_share():
    road = _road(3, 4, 10.0)
    c = coarsen(road, 2)
    assert len(c) == 4
    np.testing.assert_allclose(c.delta, [0.0, 0.5, 1.0, 1.0])
    np.testing.assert_allclose(c.braking_w, 10.0)
