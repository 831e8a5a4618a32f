"""
The in-process loop's map predictions with the online mass estimate (aux_bringup.closed_loop.MapPredictions).

A 52 t truck on the first 900 s of sodertalje_norrkoping (the road bags' simulation, from standstill), with the map
forecaster assuming the generic 40 t truck: with the estimate the forecasts simulate the truck at its estimated mass
once the estimate is trusted, and their heat into the coolant is closer to the road's own (the oracle's) than at
40 t; before that, and with the estimate off, the forecasts are those without it, bit for bit.
"""
import dataclasses

import numpy as np
import pytest

from aux_bringup.closed_loop import MapPredictions, oracle_predictions, RoadData, run_closed_loop
from aux_common.signals import V1
from aux_controller.settings import ControllerSettings
from aux_predictor.forecast import MapForecaster
from aux_predictor.mass_estimation import MassConfig
from aux_truck.routes import load_route
from aux_truck.simulation import simulate_from
from aux_truck.vehicle import load_vehicle

HEAVY_KG = 52000.0
N_STEPS = 120          # a 2 min horizon on the 1 s grid: enough to see the heat, cheap to forecast
EVERY = 10             # a prediction every 10 s, as the loop's default prediction period


class RecordingForecaster(MapForecaster):
    """A MapForecaster that keeps what it was told to simulate with."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.masses = []

    def set_mass_kg(self, mass_kg):
        self.masses.append(mass_kg)
        super().set_mass_kg(mass_kg)


@pytest.fixture(scope='module')
def heavy():
    route = load_route('sodertalje_norrkoping')
    assumed = load_vehicle()
    assert assumed.mass_kg == 40000.0
    trace = simulate_from(route, 0.0, 0.0, 900.0, dataclasses.replace(assumed, mass_kg=HEAVY_KG))
    return route, RoadData.from_trace(trace)


def predictions(route, road, **kwargs):
    mp = MapPredictions(road, route, 1.0, N_STEPS, RecordingForecaster(route, dt_s=1.0), **kwargs)
    return mp, [mp(k, float(k)) for k in range(0, len(road) - N_STEPS, EVERY)]


@pytest.fixture(scope='module')
def runs(heavy):
    route, road = heavy
    return {'on': predictions(route, road), 'off': predictions(route, road, estimate_mass=False)}


def test_the_estimate_is_used_once_trusted_and_within_two_percent(runs, heavy):
    _, road = heavy
    mp, _ = runs['on']
    in_use = np.array([m for _, m in mp.mass_in_use_kg])
    assert len(in_use) == len(runs['on'][1])
    used = np.flatnonzero(np.isfinite(in_use))
    assert len(used) > 0, 'the estimate was never trusted on the heavy drive'
    first = used[0]
    assert np.all(np.isfinite(in_use[first:])), 'once trusted on this drive, it stays trusted'
    assert np.all(np.abs(in_use[first:] / HEAVY_KG - 1.0) < 0.02)
    # the forecaster simulated each forecast at the mass in use (the assumed one before it was trusted)
    assert mp.forecaster.masses[first:] == list(in_use[first:])
    assert all(m is None for m in mp.forecaster.masses[:first])
    assert mp.forecaster.vehicle.mass_kg == pytest.approx(HEAVY_KG, rel=0.02)
    s = mp.mass_summary()
    assert s['trusted'] and abs(s['mass_kg'] / HEAVY_KG - 1.0) < 0.02 and s['assumed_kg'] == 40000.0
    assert s['forecasts_with_estimate'] == len(used) and s['in_use_from_s'] == float(first * EVERY)
    assert s['in_use_from_m'] == pytest.approx(road.distance_m[first * EVERY]) and s['in_use_from_m'] < 5000.0


def test_the_heat_forecast_is_closer_to_the_oracle_with_the_estimate(runs, heavy):
    _, road = heavy
    oracle = oracle_predictions(road, N_STEPS)
    mp, on = runs['on']
    _, off = runs['off']
    first = int(np.flatnonzero(np.isfinite([m for _, m in mp.mass_in_use_kg]))[0])
    err = {'on': [], 'off': []}
    for i in range(first, len(on)):
        truth = oracle(i * EVERY, float(i * EVERY)).data.v[:, V1]
        for name, preds in (('on', on), ('off', off)):
            err[name].append(np.sqrt(np.mean((preds[i].data.v[:, V1] - truth) ** 2)))
    on_kw, off_kw = np.mean(err['on']) / 1e3, np.mean(err['off']) / 1e3
    assert off_kw > 5.0, f'the 40 t forecast is only {off_kw:.1f} kW off the 52 t truck: no test of the estimate'
    assert on_kw < 0.5 * off_kw


def test_before_trust_and_when_off_the_forecasts_are_those_without_the_estimate(runs):
    mp, on = runs['on']
    off_mp, off = runs['off']
    assert off_mp.forecaster.masses == [] and off_mp.mass_estimator is None and off_mp.mass_summary() is None
    assert off_mp.mass_in_use_kg == [] and off_mp.forecaster.vehicle.mass_kg == 40000.0
    first = int(np.flatnonzero(np.isfinite([m for _, m in mp.mass_in_use_kg]))[0])
    assert first >= 1
    for a, b in zip(on[:first], off[:first]):
        assert np.array_equal(a.data.v, b.data.v) and np.array_equal(a.data.delta, b.data.delta)
        assert np.array_equal(a.data.engine_speed_rad_per_s, b.data.engine_speed_rad_per_s)
    # and they differ once it is trusted
    assert not np.array_equal(on[first].data.v[:, V1], off[first].data.v[:, V1])


@pytest.mark.slow
def test_the_closed_loop_uses_the_estimate_and_off_is_the_loop_without_it(heavy):
    """
    The optimal controller on the truth plant over 400 s of the heavy drive: the run's summary carries the estimate.

    With the estimate on but never trusted the run is the one with it off, series for series (the estimate acts
    through the forecaster's mass only).
    """
    route, road = heavy
    cut = road.slice(0, 400)
    s = ControllerSettings().replace(horizon_s=120.0, control_horizon_s=30.0, time_budget_s=60.0)

    def run(**kwargs):
        return run_closed_loop(cut, 'optimal', s, plant='truth', predictor='map', map_route=route, **kwargs)
    on = run()
    off = run(estimate_mass=False)
    never = run(mass_config=MassConfig(trust_samples=10 ** 6))
    m = on['summary']['mass_estimate']
    assert m['trusted'] and abs(m['mass_kg'] / HEAVY_KG - 1.0) < 0.02 and m['forecasts_with_estimate'] > 10
    assert on['summary']['inputs']['estimate_mass'] is True and off['summary']['inputs']['estimate_mass'] is False
    assert off['summary']['mass_estimate'] is None
    assert never['summary']['mass_estimate']['forecasts_with_estimate'] == 0
    for name, values in off['series'].items():
        assert np.array_equal(values, never['series'][name]), name
    assert not np.array_equal(on['series']['u1'], off['series']['u1'])
