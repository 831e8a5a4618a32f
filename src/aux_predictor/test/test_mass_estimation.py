"""The online mass estimate: hand-made samples from the balance, a simulated heavy drive, the forecast with it."""
import dataclasses
import math

import numpy as np
import pytest

from aux_common.interfaces import ForecastStart
from aux_common.units import G_MPS2
from aux_predictor.evaluation import mass_trajectory, settled_distance_m
from aux_predictor.forecast import MapForecaster
from aux_predictor.mass_estimation import MassConfig, MassEstimator
from aux_truck.routes import load_route
from aux_truck.simulation import simulate_from
from aux_truck.vehicle import load_vehicle

DT_S = 1.0


@pytest.fixture(scope='module')
def vehicle():
    return load_vehicle()


def drive_power_w(vehicle, mass_kg, v, v_next, grade, dt_s=DT_S):
    """The wheel power of the balance for a step v -> v_next in the simulation's convention, by hand."""
    angle = math.atan(grade)
    m_eff = mass_kg + vehicle.wheel_inertia_kg_m2 / vehicle.wheel_radius_m ** 2
    force = (m_eff * (v_next - v) / dt_s
             + mass_kg * G_MPS2 * (math.sin(angle) + vehicle.rolling_resistance * math.cos(angle))
             + 0.5 * vehicle.air_density_kg_per_m3 * vehicle.cda_m2 * v * v)
    return force * 0.5 * (v + v_next)


def hand_samples(vehicle, mass_kg, n, seed=0):
    """
    Give n states (t, v, grade, gear, P) at 1 s of a drive.

    Speeds 10-25 m/s, accelerations +/-0.3 m/s^2 held 5 s, grades -1..+3 % held 20 s; the power of each
    state is that of its step to the next.
    """
    rng = np.random.default_rng(seed)
    v = rng.uniform(12.0, 22.0)
    out = []
    for k in range(n):
        if k % 5 == 0:
            a = rng.uniform(-0.3, 0.3) if 10.0 < v < 25.0 else (0.2 if v <= 10.0 else -0.2)
        if k % 20 == 0:
            grade = rng.uniform(-0.01, 0.03)
        v_next = v + a * DT_S
        out.append((k * DT_S, v, grade, 12, drive_power_w(vehicle, mass_kg, v, v_next, grade)))
        v = v_next
    return out


def informative(sample):
    """Whether the estimator is to take a hand state's step: traction clearly positive."""
    return sample[-1] >= MassConfig().min_drive_power_w


def test_exact_samples_give_the_mass_back(vehicle):
    est = MassEstimator(vehicle)
    assert est.estimate().mass_kg == vehicle.mass_kg and est.estimate().n_samples == 0
    samples = hand_samples(vehicle, 52000.0, 400)
    for s in samples:
        assert (est.update(*s) == '') == informative(s)
    e = est.estimate()
    assert e.mass_kg == pytest.approx(52000.0, abs=1.0)     # the 40 t prior weighs 1e-4 of one window
    assert e.n_samples >= 10 and e.trusted and e.std_kg < 1.0
    assert 10 * e.n_samples <= e.n_states <= sum(map(informative, samples))


def test_noisy_drive_power_and_speed_converge_and_the_std_covers_the_error(vehicle):
    rng = np.random.default_rng(1)
    est = MassEstimator(vehicle)
    for t, v, grade, gear, p in hand_samples(vehicle, 52000.0, 3000, seed=2):
        # 5 kW white noise on the measured power (about 2.5 % of a typical 200 kW), 0.05 m/s on the speed
        est.update(t, v + rng.normal(0.0, 0.05), grade, gear, p + rng.normal(0.0, 5e3))
    e = est.estimate()
    assert abs(e.mass_kg - 52000.0) < 0.01 * 52000.0
    assert abs(e.mass_kg - 52000.0) < 4.0 * e.std_kg and e.std_kg < 500.0 and e.trusted


# 12 s of a 130 t truck (300 kW at a steady 15 m/s up 2 %): as it is, it moves the estimate far
POISON = {'v': 15.0, 'grade': 0.02, 'gear': 12, 'p': 300e3, 'fuel': True, 'ret': 0.0}


@pytest.mark.parametrize('change, reason', [
    (None, ''),                                          # the poison as it is: used
    ({'v': 0.0, 'p': 0.0}, 'speed'),                     # standing
    ({'gear': 0}, 'no gear'),                            # neutral
    ({'fuel': False}, 'no fuel'),                        # motoring
    ({'p': -80e3}, 'drive power'),                       # braking
    ({'ret': 50e3}, 'retarder'),
    ({'grade': 0.0}, ''),                                # steady on the flat: taken, but the window is not
    ({'p': math.nan}, 'drive_power_w is not a finite number'),
    ({'grade': 0.9}, 'grade 0.9 outside'),
    ({'v': 120.0}, 'speed_mps 120.0 outside'),
    ({'gear': None}, 'gear is not a finite number'),
])
def test_uninformative_or_bad_samples_do_not_move_the_estimate(vehicle, change, reason):
    est = MassEstimator(vehicle)
    for s in hand_samples(vehicle, 52000.0, 100):
        est.update(*s)
    before = est.estimate()
    assert before.mass_kg == pytest.approx(52000.0, abs=5.0)
    sample = dict(POISON, **(change or {}))
    for t in np.arange(200.0, 212.0):
        got = est.update(t, sample['v'], sample['grade'], sample['gear'], sample['p'], sample['fuel'], sample['ret'])
        assert reason in got and (got == '') == (reason == '')
    if change is None:
        assert est.estimate().mass_kg > 53000.0     # one 76 t window among eight of 52 t
    else:
        assert est.estimate() == before


def test_the_estimate_stays_within_its_bounds(vehicle):
    cfg = MassConfig(max_mass_kg=60000.0)
    est = MassEstimator(vehicle, config=cfg)
    for s in hand_samples(vehicle, 200000.0, 50):
        est.update(*s)
    assert est.estimate().mass_kg == 60000.0
    with pytest.raises(ValueError, match='min_mass_kg'):
        MassConfig(min_mass_kg=50000.0, max_mass_kg=40000.0)
    with pytest.raises(ValueError, match='forgetting'):
        MassConfig(forgetting=1.5)


@pytest.fixture(scope='module')
def heavy_drive(vehicle):
    """The first 900 s (about 19 km) of sodertalje_norrkoping by the road bags' simulation, at 1.3 x the mass."""
    route = load_route('sodertalje_norrkoping')
    return route, simulate_from(route, 0.0, 0.0, 900.0, dataclasses.replace(vehicle, mass_kg=1.3 * vehicle.mass_kg))


def test_a_simulated_heavy_drive_is_weighed_within_a_percent_after_two_kilometres(vehicle, heavy_drive):
    _, trace = heavy_drive
    truth = 1.3 * vehicle.mass_kg
    traj = mass_trajectory(trace, MassEstimator(vehicle))
    assert settled_distance_m(traj, truth, 0.01) < 2000.0
    assert abs(traj['mass_kg'][-1] / truth - 1.0) < 0.001
    trusted = np.flatnonzero(traj['trusted'] > 0.5)
    assert len(trusted) and traj['distance_m'][trusted[0]] < 5000.0
    # the states it leaves out: standing at the start, motoring down hills, steady cruise
    assert 0 < traj['n_states'][-1] < 0.6 * len(trace)


def test_settled_distance():
    traj = {'mass_kg': np.array([40.0, 50.0, 53.0, 52.0, 52.5]), 'distance_m': np.arange(5.0) * 100.0}
    assert settled_distance_m(traj, 52.0, 0.01) == 300.0
    assert settled_distance_m(traj, 52.0, 0.02) == 200.0
    assert settled_distance_m(dict(traj, mass_kg=traj['mass_kg'] * 0 + 40.0), 52.0, 0.02) == math.inf


def test_the_forecast_with_the_estimated_mass(vehicle, heavy_drive):
    route, heavy = heavy_drive
    grid = np.arange(0.0, 300.0)
    start = ForecastStart(0.0, 8000.0, 20.0, ambient_temp_degc=20.0)
    plain = MapForecaster(route, vehicle, traffic=None, trust=None).forecast(grid, start)
    # set back to the vehicle's own mass: the forecast is bit-identical
    mf = MapForecaster(route, vehicle, traffic=None, trust=None)
    mf.set_mass_kg(None)
    assert np.array_equal(mf.forecast(grid, start).v3_vehicle_speed_mps, plain.v3_vehicle_speed_mps)
    # the mass estimated on a drive at the right mass: the undisturbed forecast within 0.01 m/s and 0.1 kW
    right = simulate_from(route, 0.0, 0.0, 600.0, vehicle)
    est = MassEstimator(vehicle)
    mass_trajectory(right, est)
    assert est.estimate().trusted
    mf.set_mass_kg(est.estimate().mass_kg)
    fc = mf.forecast(grid, start)
    assert np.max(np.abs(fc.v3_vehicle_speed_mps - plain.v3_vehicle_speed_mps)) < 0.01
    assert np.max(np.abs(fc.v1_heat_to_coolant_w - plain.v1_heat_to_coolant_w)) < 100.0
    # the heavy truck's estimate: the forecast is the heavy truck's, not the 40 t one's
    est = MassEstimator(vehicle)
    mass_trajectory(heavy, est)
    mf.set_mass_kg(est.estimate().mass_kg)
    heavy_truth = MapForecaster(route, dataclasses.replace(vehicle, mass_kg=1.3 * vehicle.mass_kg),
                                traffic=None, trust=None).forecast(grid, start)
    fc = mf.forecast(grid, start)
    err_est = np.abs(fc.v1_heat_to_coolant_w - heavy_truth.v1_heat_to_coolant_w).mean()
    err_plain = np.abs(plain.v1_heat_to_coolant_w - heavy_truth.v1_heat_to_coolant_w).mean()
    assert err_est < 0.01 * err_plain


@pytest.mark.slow
def test_forecast_errors_with_the_estimate_on_a_heavy_drive(vehicle, heavy_drive):
    from aux_predictor.evaluation import feed_mass_estimator, forecast_errors
    route, heavy = heavy_drive
    # the drive from 200 s on (about 4 km), the estimator having weighed the truck over the first 200 s
    est = MassEstimator(vehicle)
    feed_mass_estimator(est, heavy, 0, 200)
    assert est.estimate().trusted
    rest = heavy.slice(200, len(heavy))
    kw = {'horizons_s': (60.0, 120.0), 'every_s': 60.0}
    assumed = forecast_errors(route, rest, forecaster=MapForecaster(route, vehicle), **kw)
    estimated = forecast_errors(route, rest, forecaster=MapForecaster(route, vehicle), mass_estimator=est, **kw)
    for h in (60.0, 120.0):
        assert estimated[h]['n_starts'] == assumed[h]['n_starts'] >= 9
        assert assumed[h]['rmse_v1_kw'] > 10.0 and estimated[h]['rmse_v1_kw'] < 0.5
