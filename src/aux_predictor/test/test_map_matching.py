"""Map matching on synthetic roads with known truth: accuracy, outliers, dropouts, bad input."""
import math

import numpy as np
import pytest

from aux_common.signals import Route
from aux_predictor import synthetic
from aux_predictor.evaluation import GpsScenario, matching_figures, run_matching
from aux_predictor.geo import LocalProjection, position_at_distance, route_polyline
from aux_predictor.map_matching import ACQUIRING, LOCKED, LOST, MapMatcher, RouteGeometryError, UNINITIALISED


@pytest.fixture(scope='module')
def straight():
    return synthetic.straight_route()


@pytest.fixture(scope='module')
def curved():
    return synthetic.curved_route()


@pytest.mark.parametrize('name', ['straight', 'curved'])
def test_error_bounds_with_noise_outliers_and_dropout(name, request):
    route = request.getfixturevalue(name)
    t, s, v = synthetic.trajectory(route, 700.0, start_m=3000.0, seed=2)
    scenario = GpsScenario(dropout_start_s=300.0, outlier_share=0.03)
    run = run_matching(route, t, s, v, scenario, seed=5)
    fig = matching_figures(run, scenario)
    # 5 m per-axis noise: a fix alone has 5 m along-track std; the filter must do better than 2 sigma
    # of a single fix at the 95th percentile, and stay within 20 m through the 30 s dropout.
    assert fig['p95_error_m'] < 10.0
    assert fig['max_error_in_dropout_m'] < 20.0
    assert fig['recovery_s'] == 0.0
    assert fig['outliers'] > 10 and fig['outliers_accepted'] == 0


def _feed(matcher, route, t_fix, s_fix, speed=22.0, t0=0.0, noise=None):
    """Fixes at the exact positions s_fix (plus optional noise [m] east/north), speed readings at each fix."""
    polyline = route_polyline(route)
    lat, lon = position_at_distance(route, s_fix, polyline=polyline)
    if noise is not None:
        proj = matcher.geometry.projection
        e, n = proj.to_local(lat, lon)
        lat, lon = proj.to_wgs84(e + noise[:, 0], n + noise[:, 1])
    out = []
    for k, (tk, la, lo) in enumerate(zip(t_fix, lat, lon)):
        matcher.update_speed(tk, speed)
        out.append(matcher.update_fix(tk, la, lo))
    return out


def test_start_anywhere_locks_on_after_a_few_fixes(curved):
    m = MapMatcher(curved)
    assert m.estimate(0.0).state == UNINITIALISED and m.estimate(0.0).confidence == 0.0
    t = np.arange(0.0, 5.0)
    results = _feed(m, curved, t, 12345.0 + 22.0 * t)
    assert all(r.accepted for r in results)
    e = m.estimate(4.0)
    assert e.state == LOCKED
    assert e.distance_m == pytest.approx(12345.0 + 88.0, abs=1.0)
    assert e.confidence > 0.9


def test_a_single_outlier_is_rejected_and_the_estimate_kept(straight):
    m = MapMatcher(straight)
    t = np.arange(0.0, 20.0)
    _feed(m, straight, t, 1000.0 + 22.0 * t)
    before = m.estimate(20.0)
    # 200 m ahead along the road: on the road, but inconsistent with the motion.
    lat, lon = position_at_distance(straight, before.distance_m + 200.0)
    res = m.update_fix(20.0, float(lat), float(lon))
    assert not res.accepted and 'gate' in res.reason
    after = m.estimate(20.0)
    assert after.distance_m == pytest.approx(before.distance_m, abs=0.5)
    assert after.state == LOCKED


def test_an_outlier_as_first_fix_is_recovered_from(straight):
    m = MapMatcher(straight)
    t = np.arange(0.0, 8.0)
    s = 5000.0 + 22.0 * t
    s_fix = s.copy()
    s_fix[0] += 400.0          # the very first fix is 400 m off, on the road
    results = _feed(m, straight, t, s_fix)
    assert results[0].accepted          # nothing to tell it from the truth yet
    e = m.estimate(7.0)
    assert e.state == LOCKED
    assert e.distance_m == pytest.approx(s[-1], abs=5.0)


def test_dead_reckoning_through_a_dropout_uses_the_speed(straight):
    m = MapMatcher(straight)
    t = np.arange(0.0, 60.0)
    _feed(m, straight, t, 2000.0 + 20.0 * t, speed=20.0)
    # 40 s without fixes, speed readings continue at 20 m/s.
    for tk in np.arange(60.0, 100.0, 0.1):
        m.update_speed(tk, 20.0)
    e = m.estimate(100.0)
    assert e.distance_m == pytest.approx(2000.0 + 20.0 * 100.0, abs=0.5)
    assert e.age_of_last_fix_s == pytest.approx(41.0)
    assert e.sigma_m > m.estimate(59.0).sigma_m
    # Fixes come back: accepted at once.
    res = _feed(m, straight, [100.0], [4000.0], speed=20.0)
    assert res[0].accepted


def test_speed_bias_is_learnt_from_gps(straight):
    # The speed sensor reads 3 % high; after 5 minutes of fixes a 30 s dropout drifts far less than 3 %.
    m = MapMatcher(straight)
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 300.0)
    _feed(m, straight, t, 1000.0 + 20.0 * t, speed=20.6, noise=rng.normal(0, 5.0, (300, 2)))
    for tk in np.arange(300.0, 330.0, 0.1):
        m.update_speed(tk, 20.6)
    e = m.estimate(330.0)
    assert abs(e.distance_m - (1000.0 + 20.0 * 330.0)) < 0.3 * 0.6 * 31.0  # < 30 % of the raw 18.6 m drift


@pytest.mark.parametrize('lat, lon, what', [
    (math.nan, 8.0, 'not finite'),
    (50.0, math.inf, 'not finite'),
    (95.0, 8.0, 'out of range'),
    ('x', 8.0, 'not numbers'),
])
def test_bad_coordinates_are_rejected_with_a_reason_and_the_estimate_kept(straight, lat, lon, what):
    m = MapMatcher(straight)
    t = np.arange(0.0, 10.0)
    _feed(m, straight, t, 1000.0 + 22.0 * t)
    before = m.estimate(10.0)
    res = m.update_fix(10.0, lat, lon)
    assert not res.accepted and what in res.reason
    after = m.estimate(10.0)
    assert after.distance_m == before.distance_m and after.state == LOCKED
    assert after.last_rejection == res.reason


def test_fix_far_off_the_route(straight):
    m = MapMatcher(straight)
    proj = LocalProjection.about(*route_polyline(straight))
    lat, lon = proj.to_wgs84(0.0, 3000.0)   # kilometres from a road heading 30 deg
    res = m.update_fix(0.0, float(lat), float(lon))
    assert not res.accepted and 'from the route' in res.reason
    assert m.state == UNINITIALISED
    t = np.arange(1.0, 11.0)
    _feed(m, straight, t, 1000.0 + 22.0 * t)
    before = m.estimate(10.0)
    res = m.update_fix(10.5, float(lat), float(lon))
    assert not res.accepted and 'from the road' in res.reason
    assert m.estimate(10.5).distance_m == pytest.approx(before.distance_m + 11.0, abs=0.5)


def test_many_rejections_lose_the_lock_and_the_matcher_reacquires(straight):
    m = MapMatcher(straight)
    t = np.arange(0.0, 10.0)
    _feed(m, straight, t, 1000.0 + 22.0 * t)
    # The truck is now really somewhere else (e.g. the matcher was given a wrong start): consistent
    # fixes 2 km ahead are gated out until the lock is declared lost, then re-acquired globally.
    t2 = np.arange(10.0, 30.0)
    results = _feed(m, straight, t2, 3220.0 + 22.0 * (t2 - 10.0))
    assert not results[0].accepted
    assert any(r.accepted for r in results[8:])
    e = m.estimate(29.0)
    assert e.state in (ACQUIRING, LOCKED)
    assert e.distance_m == pytest.approx(3220.0 + 22.0 * 19.0, abs=5.0)


def test_stamps_going_backwards_are_rejected(straight):
    m = MapMatcher(straight)
    _feed(m, straight, np.arange(0.0, 10.0), 1000.0 + 22.0 * np.arange(0.0, 10.0))
    lat, lon = position_at_distance(straight, 1000.0)
    res = m.update_fix(2.0, float(lat), float(lon))
    assert not res.accepted and 'older than' in res.reason
    assert not m.update_speed(math.nan, 20.0)
    assert not m.update_speed(10.0, math.nan)


def test_route_with_one_point_is_refused():
    one = Route('one', np.array([0.0]), np.array([0.0]), np.array([0.0]), np.array([20.0]), np.array([0.0]))
    with pytest.raises(RouteGeometryError, match='at least 2'):
        MapMatcher(one)
    assert issubclass(RouteGeometryError, ValueError)


def test_lost_state_when_sigma_grows_too_large(straight):
    m = MapMatcher(straight)
    _feed(m, straight, np.arange(0.0, 5.0), 1000.0 + 22.0 * np.arange(0.0, 5.0))
    # No speed readings and no fixes for an hour: the position is no longer known.
    assert not m.update_speed(3600.0, math.nan)
    assert m.estimate(3600.0).confidence < 0.01
    m.update_speed(3600.0, 20.0)
    assert m.state == LOST and m.estimate(3600.0).confidence == 0.0
    lat, lon = position_at_distance(straight, 15000.0)
    m.update_fix(3600.0, float(lat), float(lon))
    assert m.state == ACQUIRING and m.estimate(3600.0).distance_m == pytest.approx(15000.0, abs=1.0)


def test_map_with_coordinates_coarser_than_its_distances():
    # Coordinates laid 25 m apart for 100 m of route: 5 m of GPS noise is 20 m of route distance.
    # Trusting the fix as if it were 5 m would give a p95 error near 2 x 20 m; scaled it is far less.
    base = synthetic.straight_route(length_m=5000.0, step_m=25.0)
    route = Route('squeezed', base.distance_m * 4.0, base.altitude_m, base.grade, base.speed_limit_mps,
                  base.stop_duration_s, base.latitude_deg, base.longitude_deg)
    t, s, v = synthetic.trajectory(route, 600.0, start_m=1000.0, seed=4)
    scenario = GpsScenario(dropout_start_s=300.0)
    fig = matching_figures(run_matching(route, t, s, v, scenario, seed=1), scenario)
    assert fig['p95_error_m'] < 15.0
    assert fig['outliers_accepted'] <= 1


def out_and_back_route():
    """10 km out and the same road back (a return trip): every point is passed twice."""
    base = synthetic.curved_route(length_m=10000.0, step_m=20.0)
    n = len(base.distance_m)
    lat = np.concatenate([base.latitude_deg, base.latitude_deg[-2::-1]])
    lon = np.concatenate([base.longitude_deg, base.longitude_deg[-2::-1]])
    d = np.arange(2 * n - 1) * 20.0
    m = len(d)
    return Route('out_and_back', d, np.zeros(m), np.zeros(m), np.full(m, 22.0), np.zeros(m), lat, lon)


@pytest.mark.parametrize('start_m', [3000.0, 17000.0, 6500.0, 13500.0])
def test_a_return_trip_is_told_apart_by_the_motion(start_m):
    route = out_and_back_route()
    m = MapMatcher(route)
    rng = np.random.default_rng(int(start_m))
    t = np.arange(0.0, 12.0)
    _feed(m, route, t, start_m + 22.0 * t, speed=22.0, noise=rng.normal(0.0, 5.0, (len(t), 2)))
    e = m.estimate(11.0)
    assert e.state == LOCKED
    assert e.distance_m == pytest.approx(start_m + 22.0 * 11.0, abs=10.0)


def test_a_return_trip_is_ambiguous_until_the_vehicle_moves():
    route = out_and_back_route()
    m = MapMatcher(route)
    # Standing still: both carriageways fit; the matcher must not claim a lock.
    _feed(m, route, np.arange(0.0, 5.0), np.full(5, 4000.0), speed=0.0)
    e = m.estimate(4.0)
    assert e.state == ACQUIRING and e.confidence <= 0.25


def _feed_without_speed(matcher, route, t_fix, s_fix):
    polyline = route_polyline(route)
    lat, lon = position_at_distance(route, s_fix, polyline=polyline)
    return [matcher.update_fix(tk, la, lo) for tk, la, lo in zip(t_fix, lat, lon)]


@pytest.mark.parametrize('start_m', [3000.0, 17000.0])
def test_a_return_trip_is_told_apart_by_the_motion_without_speed_readings(start_m):
    # No speed sensor: each branch may advance from -2 m/s to the top speed; the other carriageway is passed the
    # other way (its route distance falls), so the motion rules it out. Fixes every 2 s, late on the clock. (Between
    # fixes closer than about 1.3 s apart at 22 m/s the backward advance stays inside the fixes' noise slack, 28 m at
    # 5 m, and the branches are told apart only by max_ambiguous_fixes: doc/testing.md.)
    route = out_and_back_route()
    m = MapMatcher(route)
    t = 1000.0 + 2.0 * np.arange(8)
    results = _feed_without_speed(m, route, t, start_m + 22.0 * (t - t[0]))
    assert all(r.accepted for r in results)
    e = m.estimate(t[-1])
    assert e.state == LOCKED and e.confidence > 0.5
    assert e.distance_m == pytest.approx(start_m + 22.0 * (t[-1] - t[0]), abs=10.0)


@pytest.mark.parametrize('dt_s', [1.0, 3.0])
def test_a_return_trip_with_speed_readings_settles_on_the_branch_that_moves_with_them(dt_s):
    route = out_and_back_route()
    for start_m in (6500.0, 13500.0):
        m = MapMatcher(route)
        t = 500.0 + dt_s * np.arange(int(24 / dt_s))
        _feed(m, route, t, start_m + 22.0 * (t - t[0]), speed=22.0)
        e = m.estimate(t[-1])
        assert e.state == LOCKED
        assert e.distance_m == pytest.approx(start_m + 22.0 * (t[-1] - t[0]), abs=5.0)


def test_standing_on_a_return_trip_the_branches_are_dropped_after_max_ambiguous_fixes():
    # Standing still both carriageways fit; after cfg.max_ambiguous_fixes fixes the hypotheses are given up and the
    # filter's own branch locks.
    from aux_predictor.map_matching import MatcherConfig
    route = out_and_back_route()
    m = MapMatcher(route, MatcherConfig(max_ambiguous_fixes=10))
    t = np.arange(0.0, 10.0)
    _feed(m, route, t, np.full(len(t), 4000.0), speed=0.0)    # the first fix starts; 9 more are ambiguous
    e = m.estimate(9.0)
    assert e.state == ACQUIRING and e.confidence <= 0.25      # half the trust of acquiring, shared by two branches
    _feed(m, route, [10.0], [4000.0], speed=0.0)              # the 10th ambiguous fix
    e = m.estimate(10.0)
    assert e.state == LOCKED and e.confidence > 0.5
    assert min(abs(e.distance_m - 4000.0), abs(e.distance_m - (route.length_m - 4000.0))) < 5.0


def test_every_rejection_is_counted_and_names_its_candidate(straight):
    m = MapMatcher(straight)
    assert (m.n_accepted, m.n_rejected) == (0, 0)
    m.record_rejection('receiver reports no fix')
    assert m.n_rejected == 1 and m.estimate().last_rejection == 'receiver reports no fix'
    proj = LocalProjection.about(*route_polyline(straight))
    lat, lon = proj.to_wgs84(0.0, 3000.0)   # far off the road
    res = m.update_fix(0.0, float(lat), float(lon))
    assert m.n_rejected == 2 and not res.accepted
    assert math.isfinite(res.candidate_distance_m) and res.cross_track_m > 1000.0
    res = m.update_fix(1.0, float('nan'), 8.0)
    assert m.n_rejected == 3 and 'not finite' in res.reason
    t = np.arange(2.0, 6.0)
    _feed(m, straight, t, 1000.0 + 22.0 * (t - 2.0))
    assert (m.n_accepted, m.n_rejected) == (4, 3)
