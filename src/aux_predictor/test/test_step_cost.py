"""
The per-step rewrites of issue 17 (doc/predictor.md, "CPU per step") against the formulas they replace.

Each rewritten function is checked bit for bit against the previous formula, written out plainly here,
on a few hundred random inputs, and against hand-computed cases.
"""
import dataclasses
import math

import numpy as np
import pytest

from aux_common.interfaces import Forecast, ForecastError, ForecastStart
from aux_common.signals import Route, TRACE_FIELDS, VehicleTrace
from aux_predictor import synthetic
from aux_predictor.forecast import _interval_ends, forecast_from_trace, resample, Resampler, TraceColumns
from aux_predictor.geo import LocalProjection, RouteGeometry
from aux_predictor.map_matching import MapMatcher, window_choice
from aux_predictor.node_loop import PredictorLoop
from aux_predictor.predictor import Predictor, PredictorConfig


# -- reference formulas (the code before the rewrite) ----------------------------------------------

def old_resample(trace_time_s, values, grid):
    t = np.asarray(trace_time_s, dtype=float)
    x = np.asarray(values, dtype=float)
    lo = np.searchsorted(t, grid, side='left')
    hi = np.searchsorted(t, _interval_ends(grid), side='left')
    csum = np.concatenate([[0.0], np.cumsum(x)])
    count = hi - lo
    mean = (csum[hi] - csum[lo]) / np.maximum(count, 1)
    held = x[np.clip(np.searchsorted(t, grid, side='right') - 1, 0, len(x) - 1)]
    single = x[np.clip(lo, 0, len(x) - 1)]
    return np.where(count > 1, mean, np.where(count == 1, single, held))


def old_forecast_from_trace(source, trace, t0_s, grid, start):
    rel = np.asarray(trace.time_s, dtype=float) - t0_s
    keep = rel >= -1e-9
    if not keep.any():
        raise ForecastError('ends before the start')
    rel = rel[keep]

    def field(name):
        return old_resample(rel, np.asarray(getattr(trace, name), dtype=float)[keep], grid)
    v1 = old_resample(rel, (np.asarray(trace.engine_heat_to_coolant_w, dtype=float)
                            + np.asarray(trace.retarder_heat_w, dtype=float))[keep], grid)
    distance = np.interp(grid, rel, np.asarray(trace.distance_m, dtype=float)[keep])
    delta = (field('fuel_injected') >= 0.5) | (grid > rel[-1] + 1e-9)
    return Forecast(
        source=source, stamp_s=float(start.stamp_s), confidence=float(start.confidence),
        distance_m=float(start.distance_m), time_from_stamp_s=grid.copy(), distance_ahead_m=distance,
        v1_heat_to_coolant_w=v1, v2_charge_air_heat_w=field('charge_air_heat_w'),
        v3_vehicle_speed_mps=field('speed_mps'), v4_electrical_load_w=field('electrical_load_w'),
        fuel_injected=delta, ambient_temp_degc=float(start.ambient_temp_degc),
        drive_power_w=field('drive_power_w'), retarder_power_w=field('retarder_power_w'),
        engine_speed_rad_per_s=field('engine_speed_rad_per_s'))


def old_window_choice(cand, cross, s_pred, max_cross_track_m):
    cand, cross = np.asarray(cand), np.asarray(cross)
    padded = np.concatenate([[np.inf], cross, [np.inf]])
    local_min = (cross <= padded[:-2]) & (cross <= padded[2:])
    near = local_min & (cross <= max_cross_track_m)
    if near.any():
        return int(np.flatnonzero(near)[np.argmin(np.abs(cand[near] - s_pred))])
    return int(np.argmin(cross))


def old_segment_range(distance_m, lo_m, hi_m):
    n_seg = len(distance_m) - 1
    i0 = int(np.clip(np.searchsorted(distance_m, lo_m, side='right') - 1, 0, n_seg - 1))
    i1 = int(np.clip(np.searchsorted(distance_m, hi_m, side='left'), i0 + 1, n_seg))
    return i0, i1


class OldMatcher(MapMatcher):
    """The filter's steps as they were (NumPy on 3-vectors, F, Q, H, I and outer products built per call)."""

    def _predicted(self, stamp_s):
        dt = max(0.0, stamp_s - self._t_s) if math.isfinite(self._t_s) else 0.0
        f = np.array([[1.0, dt, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        qa = self.config.accel_sigma_mps2 ** 2
        q = np.array([[qa * dt ** 3 / 3.0, qa * dt ** 2 / 2.0, 0.0],
                      [qa * dt ** 2 / 2.0, qa * dt, 0.0],
                      [0.0, 0.0, self.config.speed_bias_drift_mps ** 2 * dt]])
        x = f @ self._x
        p = f @ self._p @ f.T + q
        x[0] = min(max(x[0], 0.0), float(self.geometry.distance_m[-1]))
        x[1] = max(x[1], 0.0)
        return x, p

    def _update(self, z, h, r):
        h = np.array(h, dtype=float)
        s = float(h @ self._p @ h) + r
        k = self._p @ h / s
        self._x = self._x + k * (z - float(h @ self._x))
        a = np.eye(3) - np.outer(k, h)
        self._p = a @ self._p @ a.T + r * np.outer(k, k)
        self._x[0] = min(max(self._x[0], 0.0), float(self.geometry.distance_m[-1]))
        self._x[1] = max(self._x[1], 0.0)


class _OldWindow:
    """RouteGeometry's window search as before: NumPy project and searchsorted (for OldMatcher)."""

    def __init__(self, geometry):
        self.g = geometry

    def __getattr__(self, name):
        return getattr(self.g, name)

    def segment_range(self, lo_m, hi_m):
        return old_segment_range(self.g.distance_m, lo_m, hi_m)

    def project_window(self, lat, lon, i0, i1):
        cand, cross = self.g.project(lat, lon, i0, i1)
        return cand.tolist(), cross.tolist()


# -- the tests -------------------------------------------------------------------------------------

@pytest.fixture(scope='module')
def curved_geometry():
    route = synthetic.curved_route()
    # a few zero-length segments (repeated coordinates), as coarse maps have
    lat, lon = np.array(route.latitude_deg), np.array(route.longitude_deg)
    lat[101], lon[101] = lat[100], lon[100]
    lat[501], lon[501] = lat[500], lon[500]
    return RouteGeometry(dataclasses.replace(route, latitude_deg=lat, longitude_deg=lon))


def test_project_window_is_project_bit_for_bit(curved_geometry):
    g = curved_geometry
    rng = np.random.default_rng(3)
    n_seg = len(g.seg_d0)
    for _ in range(400):
        i0 = int(rng.integers(0, n_seg - 1))
        i1 = int(min(n_seg, i0 + rng.integers(1, 40)))
        k = int(rng.integers(max(i0 - 5, 0), min(i1 + 5, n_seg)))
        s = rng.uniform(g.distance_m[k], g.distance_m[k + 1])
        lat = float(np.interp(s, g.distance_m, g.route.latitude_deg)) + rng.normal(0.0, 2e-4)
        lon = float(np.interp(s, g.distance_m, g.route.longitude_deg)) + rng.normal(0.0, 2e-4)
        cand, cross = g.project(lat, lon, i0, i1)
        cand_w, cross_w = g.project_window(lat, lon, i0, i1)
        assert np.array_equal(cand, cand_w) and np.array_equal(cross, cross_w)
        assert all(type(c) is float for c in cand_w + cross_w)


def test_project_window_by_hand_on_a_straight_road_along_the_equator():
    # Two vertices 0.01 deg of longitude apart on the equator (1113.195 m: a * pi / 180 * 0.01), a fix
    # 1e-4 deg of latitude north of the middle: 11.0574 m off the road (M0 = a (1 - e2) = 6 335 439.3 m
    # at the equator), half way along.
    length = 6378137.0 * math.pi / 180.0 * 0.01
    route = Route('equator', np.array([0.0, length]), np.zeros(2), np.zeros(2), np.full(2, 20.0), np.zeros(2),
                  np.array([0.0, 0.0]), np.array([0.0, 0.01]))
    g = RouteGeometry(route)
    cand, cross = g.project_window(1e-4, 0.005, 0, 1)
    assert cand[0] == pytest.approx(0.5 * length, abs=1e-3)
    assert cross[0] == pytest.approx(6335439.327 * math.pi / 180.0 * 1e-4, abs=1e-3)
    # beyond the end the nearest point is the end vertex: t clipped to 1
    cand, cross = g.project_window(0.0, 0.02, 0, 1)
    assert cand[0] == length
    assert cross[0] == pytest.approx(length, rel=1e-6)


def test_segment_range_is_the_searchsorted_formula():
    rng = np.random.default_rng(4)
    d = np.concatenate([[0.0], np.cumsum(rng.uniform(1.0, 200.0, 300))])
    route = Route('r', d, np.zeros(d.size), np.zeros(d.size), np.full(d.size, 20.0), np.zeros(d.size))
    g = RouteGeometry(route)
    cases = [(d[k], d[k]) for k in range(0, d.size, 7)] + [(-50.0, 10.0), (d[-1] + 5, d[-1] + 9),
                                                           (-math.inf, math.inf), (math.nan, 100.0)]
    cases += [tuple(sorted(rng.uniform(-100.0, d[-1] + 100.0, 2))) for _ in range(400)]
    for lo, hi in cases:
        assert g.segment_range(lo, hi) == old_segment_range(d, lo, hi), (lo, hi)


def test_segment_range_by_hand():
    d = np.array([0.0, 100.0, 200.0, 300.0])
    g = RouteGeometry(Route('r', d, np.zeros(4), np.zeros(4), np.full(4, 20.0), np.zeros(4)))
    assert g.segment_range(150.0, 250.0) == (1, 3)
    assert g.segment_range(100.0, 100.0) == (1, 2)     # a vertex: the segment that starts there
    assert g.segment_range(-10.0, 5.0) == (0, 1)
    assert g.segment_range(400.0, 500.0) == (2, 3)


def test_window_choice_is_the_old_numpy_choice():
    rng = np.random.default_rng(9)
    for _ in range(500):
        n = int(rng.integers(1, 12))
        # coarse values, so that ties occur: equal neighbours, two branches as near the prediction
        cand = np.cumsum(rng.integers(0, 4, n) * 10.0).tolist()
        cross = (rng.integers(0, 8, n) * 10.0).tolist()
        s_pred = float(rng.choice(cand)) + float(rng.choice([0.0, 5.0, -5.0, 15.0]))
        assert window_choice(cand, cross, s_pred, 30.0) == old_window_choice(cand, cross, s_pred, 30.0)


def test_window_choice_by_hand():
    # two branches (local minima 5 m at 100 m and 8 m at 400 m): the one nearer the prediction
    cand, cross = [0.0, 100.0, 200.0, 300.0, 400.0], [20.0, 5.0, 25.0, 12.0, 8.0]
    assert window_choice(cand, cross, 350.0, 30.0) == 4
    assert window_choice(cand, cross, 120.0, 30.0) == 1
    assert window_choice(cand, cross, 350.0, 6.0) == 1        # only the 5 m branch within reach
    assert window_choice(cand, cross, 350.0, 4.0) == 1        # none within reach: the nearest point


def _random_trace(rng, n, ordered=True):
    t = np.cumsum(rng.uniform(0.2, 2.0, n)) - 5.0
    if not ordered:
        t[rng.integers(1, n)] -= 3.0
    fields = {name: rng.uniform(-1e5, 1e5, n) for name in TRACE_FIELDS}
    fields.update(time_s=t, fuel_injected=(rng.random(n) < 0.6).astype(float),
                  distance_m=np.cumsum(rng.uniform(0.0, 30.0, n)))
    return VehicleTrace('random', **fields)


def test_resample_and_resampler_are_the_old_formula():
    rng = np.random.default_rng(5)
    for _ in range(300):
        trace = _random_trace(rng, int(rng.integers(1, 200)))
        step = float(rng.choice([0.3, 1.0, 2.5, 7.0]))
        grid = np.arange(0.0, float(rng.uniform(step, 300.0)), step)
        t = trace.time_s
        x = trace.charge_air_heat_w
        assert np.array_equal(resample(t, x, grid), old_resample(t, x, grid))
        assert np.array_equal(Resampler(t, grid)(trace.speed_mps), old_resample(t, trace.speed_mps, grid))


def test_resample_by_hand():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    x = np.array([1.0, 3.0, 5.0, 7.0])
    # intervals [0, 2), [2, 4): means 2 and 6; a grid past the end holds the last sample
    assert np.array_equal(Resampler(t, np.array([0.0, 2.0]))(x), [2.0, 6.0])
    assert np.array_equal(Resampler(t, np.array([0.0, 5.0]))(x), [4.0, 7.0])


@pytest.mark.parametrize('ordered', [True, False])
def test_forecast_from_trace_is_the_old_one_bit_for_bit(ordered):
    rng = np.random.default_rng(6 if ordered else 7)
    for _ in range(200):
        trace = _random_trace(rng, int(rng.integers(2, 600)), ordered)
        grid = np.arange(0.0, float(rng.choice([5.0, 60.0, 600.0])), float(rng.choice([1.0, 2.0])))
        t0 = float(rng.uniform(trace.time_s[0] - 2.0, trace.time_s[-1] + 2.0))
        start = ForecastStart(t0, 100.0, 10.0, 20.0, t0)
        try:
            expected = old_forecast_from_trace('oracle', trace, t0, grid, start)
        except ForecastError:
            with pytest.raises(ForecastError):
                forecast_from_trace('oracle', trace, t0, grid, start, TraceColumns(trace))
            continue
        for columns in (None, TraceColumns(trace)):
            got = forecast_from_trace('oracle', trace, t0, grid, start, columns)
            for f in dataclasses.fields(Forecast):
                a, b = getattr(got, f.name), getattr(expected, f.name)
                if isinstance(b, np.ndarray):
                    assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), f.name
                else:
                    assert a == b or (a != a and b != b), f.name


def _fixes(route, rng, n=600):
    """Fixes along the route at 20 m/s with 5 m noise, some outliers and a dropout; speed readings."""
    proj = LocalProjection.about(route.latitude_deg, route.longitude_deg)
    e, nn = proj.to_local(route.latitude_deg, route.longitude_deg)
    out = []
    for k in range(n):
        s = 500.0 + 20.0 * k
        ek, nk = np.interp(s, route.distance_m, e), np.interp(s, route.distance_m, nn)
        ek, nk = ek + rng.normal(0.0, 5.0), nk + rng.normal(0.0, 5.0)
        if rng.random() < 0.05:
            ek += rng.choice([-1.0, 1.0]) * rng.uniform(40.0, 300.0)
        lat, lon = proj.to_wgs84(ek, nk)
        out.append((float(k), float(lat), float(lon), 20.0 * 1.02 + rng.normal(0.0, 0.2), 200 < k < 230))
    return out


@pytest.mark.parametrize('make', [synthetic.curved_route, synthetic.straight_route])
def test_matcher_is_the_old_filter_and_window_choice_bit_for_bit(make):
    route = make()
    rng = np.random.default_rng(8)
    new, old = MapMatcher(route), OldMatcher(route)
    old.geometry = _OldWindow(old.geometry)
    accepted = 0
    for stamp, lat, lon, speed, dropout in _fixes(route, rng):
        assert new.update_speed(stamp, speed) == old.update_speed(stamp, speed)
        if not dropout:
            a, b = new.update_fix(stamp + 0.5, lat, lon), old.update_fix(stamp + 0.5, lat, lon)
            assert a == b or (a.accepted == b.accepted and a.reason == b.reason
                              and a.candidate_distance_m == b.candidate_distance_m
                              and math.isnan(a.cross_track_m) and math.isnan(b.cross_track_m))
            accepted += a.accepted
        assert new._x.tobytes() == old._x.tobytes() and new._p.tobytes() == old._p.tobytes()
        assert new.estimate(stamp + 0.7) == old.estimate(stamp + 0.7)
    assert 500 < accepted < 600 and new.n_rejected > 10      # outliers were rejected, the rest taken


class _Msg:
    """A message: its fields as attributes."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


def _state(t_s, speed):
    return _Msg(speed_mps=speed, ambient_temp_degc=20.0, time_s=t_s, acceleration_mps2=0.0, grade=0.0, gear=12,
                drive_power_w=50e3, fuel_injected=True, retarder_power_w=0.0)


def _fix(lat, lon):
    return _Msg(latitude=lat, longitude=lon, status=_Msg(status=0), position_covariance=np.zeros(9),
                position_covariance_type=0)


def test_loop_takes_the_fixes_stamped_before_a_state_and_publishes_on_the_node_periods():
    route = synthetic.straight_route()
    trace = VehicleTrace('straight', **{name: np.zeros(100) for name in TRACE_FIELDS
                                        if name not in ('time_s', 'distance_m', 'speed_mps')},
                         time_s=np.arange(100.0), distance_m=20.0 * np.arange(100.0), speed_mps=np.full(100, 20.0))
    p = Predictor(PredictorConfig(mode='oracle'), route=route, oracle_trace=trace)
    loop = PredictorLoop(p, np.arange(0.0, 30.0))
    lat, lon = route.latitude_deg, route.longitude_deg
    predicted, statuses, progress = [], [], []
    for k in range(30):
        stamp = 1_000_000_000 * k
        s = 20.0 * k
        # this step's fix arrives before its state but is stamped the same: it waits for the next state
        loop.add_fix(stamp, _fix(float(np.interp(s, route.distance_m, lat)),
                                 float(np.interp(s, route.distance_m, lon))))
        step = loop.on_vehicle(stamp, _state(float(k), 20.0), 10.0, progress_period_s=7.0)
        assert [t for t, _ in step.fixes] == ([] if k == 0 else [stamp - 1_000_000_000])
        assert all(r.accepted for _, r in step.fixes)
        if step.forecast is not None:
            predicted.append(k)
        if step.status is not None:
            statuses.append(k)
        if step.progress:
            progress.append(k)
    assert predicted == [0, 10, 20] and statuses == [0, 5, 10, 15, 20, 25]
    assert progress == [0, 7, 14, 21, 28]
    assert p.matcher.n_accepted == 29


def test_loop_reports_a_refused_state_and_a_failed_prediction():
    route = synthetic.straight_route()
    loop = PredictorLoop(Predictor(PredictorConfig(mode='oracle'), route=route), np.arange(0.0, 30.0))
    step = loop.on_vehicle(0, _state(0.0, math.nan), 10.0)
    assert 'speed_mps nan is not a speed' in step.refused
    assert step.forecast is None and step.status is None and not step.forecast_error and not step.progress
    step = loop.on_vehicle(1_000_000_000, _state(1.0, 20.0), 10.0)     # oracle mode without a trace
    assert not step.refused and step.forecast is None
    assert step.forecast_error == 'no prediction: oracle mode without a recorded trace'
    assert step.status is not None and step.status.level == 2
    assert step.progress   # the default period: after every accepted state
    # the failed prediction is due again at the next state
    assert loop.on_vehicle(2_000_000_000, _state(2.0, 20.0), 10.0).forecast_error
