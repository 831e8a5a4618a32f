"""The traffic factor: its measurement against the reference drive, its decay, and the forecast it gives."""
import math

import numpy as np
import pytest

from aux_common.interfaces import ForecastStart
from aux_common.signals import Route
from aux_predictor.forecast import MapForecaster
from aux_predictor.traffic import (decayed_factor, reference_elapsed_s, ReferenceDrive, scaled_route,
                                   time_at_reference_elapsed, TrafficConfig, TrafficEstimator, TrustConfig,
                                   TrustedHorizon)


def flat_route(length_m=40000.0, limit_kmh=72.0, step_m=100.0, stop_at_m=None):
    d = np.arange(0.0, length_m + 1e-9, step_m)
    stops = np.zeros_like(d)
    if stop_at_m is not None:
        stops[np.searchsorted(d, stop_at_m)] = 30.0
    return Route('flat', d, np.zeros_like(d), np.zeros_like(d), np.full_like(d, limit_kmh / 3.6), stops)


def steady_reference(speed_mps=20.0, length_m=40000.0):
    d = np.linspace(0.0, length_m, 401)
    return ReferenceDrive(d, d / speed_mps)


def test_decay_and_its_clock_by_hand():
    # f0 = 0.5, tau = 180 s: f(180) = 1 - 0.5 / e = 0.8161; u(180) = 180 - 0.5 * 180 * (1 - 1/e) = 123.11 s
    assert decayed_factor(0.5, 180.0, 180.0) == pytest.approx(1.0 - 0.5 / math.e, rel=1e-12)
    assert reference_elapsed_s(0.5, 180.0, 180.0) == pytest.approx(180.0 - 90.0 * (1.0 - 1.0 / math.e), rel=1e-12)
    u = np.array([0.0, 10.0, 123.1058, 500.0, 2000.0])
    t = time_at_reference_elapsed(0.5, u, 180.0)
    assert t[2] == pytest.approx(180.0, abs=0.01)
    assert np.allclose(reference_elapsed_s(0.5, t, 180.0), u, atol=0.01)
    assert np.all(decayed_factor(1.0, [0.0, 50.0, 1e4], 60.0) == 1.0)


def test_estimator_measures_half_the_map_speed_and_needs_half_a_window():
    est = TrafficEstimator(steady_reference(20.0), TrafficConfig(window_s=60.0))
    for t in np.arange(0.0, 21.0, 10.0):              # 20 s of history: not yet half a window
        est.observe(t, 5000.0 + 10.0 * t)
    assert not est.ready() and est.factor(20.0) == 1.0
    for t in np.arange(30.0, 121.0, 10.0):
        est.observe(t, 5000.0 + 10.0 * t)
    assert est.ready()
    assert est.raw_factor(120.0) == pytest.approx(0.5, rel=1e-9)   # over the last 60 s only
    assert est.factor(120.0) == pytest.approx(0.5, rel=1e-9)
    assert math.isnan(est.raw_factor(120.0 + 61.0))               # stale history: no factor
    assert est.factor(120.0 + 61.0) == 1.0


def test_estimator_clips_dead_band_standing_and_jumps():
    cfg = TrafficConfig(window_s=60.0, deadband=0.03, min_factor=0.05)
    est = TrafficEstimator(steady_reference(20.0), cfg)
    for t in np.arange(0.0, 61.0, 10.0):
        est.observe(t, 1000.0 + 19.8 * t)               # 1 % slower than the map: inside the dead band
    assert est.raw_factor(60.0) == pytest.approx(0.99) and est.factor(60.0) == 1.0
    est.reset()
    for t in np.arange(100.0, 161.0, 10.0):
        est.observe(t, 3000.0)                           # standing: the floor
    assert est.raw_factor(160.0) == 0.0 and est.factor(160.0) == 0.05
    est.observe(170.0, 9000.0)                          # 6 km in 10 s: the matching jumped, history dropped
    assert not est.ready() and est.factor(170.0) == 1.0
    off = TrafficEstimator(steady_reference(20.0), TrafficConfig(enabled=False))
    for t in np.arange(0.0, 61.0, 10.0):
        off.observe(t, 10.0 * t)
    assert off.factor(60.0) == 1.0


def test_reference_drive_counts_the_scheduled_stop_in_the_stretch_over_it():
    class Trace:
        time_s = np.arange(7.0)
        distance_m = np.array([0.0, 10.0, 20.0, 20.0, 20.0, 30.0, 40.0])
        speed_mps = np.array([10.0, 10.0, 0.0, 0.0, 0.0, 10.0, 10.0])
    ref = ReferenceDrive.of_trace(Trace)
    assert np.array_equal(ref.distance_m, [0, 10, 20, 30, 40]) and np.array_equal(ref.time_s, [0, 1, 2, 5, 6])
    # a truck that stood there as long as the map says made the map's speed over the stretch
    est = TrafficEstimator(ref, TrafficConfig(window_s=6.0, min_reference_speed_mps=1.0))
    for t, s in zip(Trace.time_s, Trace.distance_m):
        est.observe(t, s)
    assert est.raw_factor(6.0) == pytest.approx(1.0)


def test_no_factor_where_the_map_driver_starts_from_standstill():
    """Near the route's start the reference is slow: 7 m of matching error would read as 7 % slower."""
    d = np.array([0.0, 5.0, 20.0, 100.0, 1000.0, 3000.0])
    t = np.array([0.0, 3.0, 6.0, 12.0, 56.0, 156.0])
    ref = ReferenceDrive(d, t, speed_mps=[0.0, 3.0, 6.0, 15.0, 20.0, 20.0])
    est = TrafficEstimator(ref, TrafficConfig(window_s=60.0))
    est.observe(0.0, 7.0)               # standing at the start, the fix 7 m off
    est.observe(60.0, 1000.0)
    assert math.isnan(est.raw_factor(60.0)) and est.factor(60.0) == 1.0
    est.observe(120.0, 2200.0)          # from 1000 m on the map's driver cruises: measured (20 / 20 m/s)
    assert est.raw_factor(120.0) == pytest.approx(1.0)


def test_scaled_route_scales_the_limits_ahead_only():
    route = flat_route(stop_at_m=20000.0)
    cfg = TrafficConfig(decay_tau_s=180.0, grid_m=50.0)
    ref = steady_reference(20.0)
    r = scaled_route(route, 5000.0, 0.5, cfg, ref, 600.0)
    lim = np.interp(r.distance_m, r.distance_m, r.speed_limit_mps)
    at_start = np.searchsorted(r.distance_m, 5000.0)
    assert lim[at_start] == pytest.approx(0.5 * 20.0)
    assert np.all(lim[r.distance_m < 5000.0] == 20.0)           # behind the truck: the map's
    assert np.all(np.diff(lim[at_start:]) >= -1e-12)              # recovering toward the map's limit
    # 20 km on, the reference needs 750 s = 4.2 tau: within 1 % of the limit, the stop kept
    k = np.searchsorted(r.distance_m, 20000.0)
    assert r.distance_m[k] == 20000.0 and r.stop_duration_s[k] == 30.0 and r.stop_duration_s.sum() == 30.0
    assert 0.99 * 20.0 < lim[k] <= 20.0
    assert np.array_equal(np.unique(r.grade), [0.0]) and r.length_m == route.length_m


def test_forecast_after_a_stretch_at_half_the_map_speed_follows_the_decay():
    """
    Hand-made case: flat road, limit 72 km/h (the map drives 20 m/s), the truck made 10 m/s for 60 s.

    The forecast then starts at 10 m/s, and at t = tau the factor is 1 - 0.5 / e: 16.32 m/s.
    """
    tau = 180.0
    mf = MapForecaster(flat_route(), traffic=TrafficConfig(decay_tau_s=tau), reference=steady_reference(20.0))
    grid = np.arange(0.0, 600.0)
    first = mf.forecast(grid, ForecastStart(stamp_s=0.0, distance_m=5000.0, speed_mps=10.0))
    assert mf.last_traffic_factor == 1.0
    assert first.v3_vehicle_speed_mps[int(tau)] == pytest.approx(20.0, abs=0.2)     # no history: the map's speed
    for t in np.arange(10.0, 61.0, 10.0):
        fc = mf.forecast(grid, ForecastStart(stamp_s=t, distance_m=5000.0 + 10.0 * t, speed_mps=10.0))
    assert mf.last_traffic_factor == pytest.approx(0.5)
    v = fc.v3_vehicle_speed_mps
    expected = 20.0 * decayed_factor(0.5, grid, tau)
    assert v[int(tau)] == pytest.approx(20.0 * (1.0 - 0.5 / math.e), rel=0.02)
    assert np.max(np.abs(v[10:] - expected[10:])) < 0.05 * 20.0
    off = MapForecaster(flat_route(), traffic=None)
    for t in np.arange(0.0, 61.0, 10.0):
        fc_off = off.forecast(grid, ForecastStart(stamp_s=t, distance_m=5000.0 + 10.0 * t, speed_mps=10.0))
    assert fc_off.v3_vehicle_speed_mps[int(tau)] == pytest.approx(20.0, abs=0.2)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match='decay_tau_s'):
        TrafficConfig(decay_tau_s=0.0)
    with pytest.raises(ValueError, match='min_factor'):
        TrafficConfig(min_factor=0.0)
    with pytest.raises(ValueError, match='strictly increasing'):
        ReferenceDrive([0.0, 0.0, 1.0], [0.0, 1.0, 2.0])


def test_trusted_horizon_by_hand():
    """A forecast at 20 m/s; 60 s later the truck is 600 m short: e / a = 10 m/s, trusted 250 m / 10 m/s = 25 s."""
    trust = TrustedHorizon(TrustConfig(window_s=60.0, error_m=250.0))
    grid = np.arange(0.0, 600.0)
    trust.record(0.0, grid, 1000.0 + 20.0 * grid)
    assert trust.horizon_s(20.0, 1400.0) == math.inf          # 20 s old: less than half a window
    assert trust.horizon_s(60.0, 1000.0 + 600.0) == pytest.approx(25.0)
    assert trust.horizon_s(60.0, 1000.0 + 1200.0) == math.inf  # where it said
    assert trust.horizon_s(60.0, 1000.0 + 1195.0) == pytest.approx(250.0 * 60.0 / 5.0)
    assert trust.horizon_s(200.0, 0.0) == math.inf            # no forecast young enough to compare


def _drive(speed_of_t, t_end_s, dt_s=1.0):
    t = np.arange(0.0, t_end_s + dt_s, dt_s)
    v = np.array([speed_of_t(x) for x in t])
    return t, v, 2000.0 + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt_s)])


def test_trusted_horizon_falls_in_a_jam_and_recovers():
    """
    Flat road at 20 m/s, a jam at 2 m/s from 300 s to 600 s the map does not know, then 20 m/s again.

    Forecasts every 10 s from the true position and speed: all of the horizon trusted before the jam,
    less than a minute entering it, and all of it again a few minutes after it.
    """
    def speed(t):
        return 2.0 if 300.0 <= t < 600.0 else 20.0
    t, v, s = _drive(speed, 1200.0)
    mf = MapForecaster(flat_route(60000.0), reference=steady_reference(20.0, 60000.0))
    grid = np.arange(0.0, 300.0)
    trusted, factor = {}, {}
    for t0 in np.arange(0.0, 1201.0, 10.0):
        k = int(t0)
        fc = mf.forecast(grid, ForecastStart(stamp_s=t0, distance_m=s[k], speed_mps=v[k]))
        trusted[t0], factor[t0] = fc.trusted_horizon_s, mf.last_traffic_factor
    assert all(trusted[x] == math.inf for x in np.arange(0.0, 301.0, 10.0))
    assert min(trusted[x] for x in np.arange(310.0, 400.0, 10.0)) < 60.0
    assert factor[360.0] == pytest.approx(0.1, abs=0.02)        # 2 against 20 m/s over the last minute
    assert all(trusted[x] == math.inf for x in np.arange(900.0, 1201.0, 10.0))
    assert factor[1200.0] == 1.0
