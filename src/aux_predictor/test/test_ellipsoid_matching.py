"""
Map matching on the WGS84 ellipsoid (aux_predictor.geo.RouteGeometry) against fixes built on it.

A fix is put a known distance beside a known point of the road, in the exact tangent plane at that
point (pymap3d, an implementation nobody here wrote); its along-route distance and cross-track
distance are then known. The former flat projection (the route's LocalProjection for map and fix)
is measured beside it: its scale error reaches 2 % on the bundled routes (doc/predictor.md).
"""
import numpy as np
import pymap3d
import pytest

from aux_predictor.geo import route_polyline, RouteGeometry
from aux_truck.routes import bundled_routes, load_route


def fixes_beside_the_road(route, n=300, offset_m=20.0, seed=0):
    """(lat, lon, true along-route distance, vertex index) of n fixes offset_m left or right of the road."""
    rng = np.random.default_rng(seed)
    lat, lon = route_polyline(route)
    d = np.asarray(route.distance_m, dtype=float)
    out = []
    for i in rng.choice(len(lat) - 1, size=n, replace=False):
        f = rng.uniform(0.1, 0.9)
        # a point of the segment: on the chord between its vertices (a map segment is straight on the
        # ground; over the longest bundled segment, 3.4 km, it sags 0.2 m below the ellipsoid)
        a = np.array(pymap3d.geodetic2ecef(lat[i], lon[i], 0.0))
        b = np.array(pymap3d.geodetic2ecef(lat[i + 1], lon[i + 1], 0.0))
        la, lo, _ = pymap3d.ecef2geodetic(*(a + f * (b - a)))
        e1, n1, _ = pymap3d.geodetic2enu(lat[i + 1], lon[i + 1], 0.0, la, lo, 0.0)
        h = np.hypot(e1, n1)
        if h < 1.0:
            continue
        c = offset_m * rng.choice([-1.0, 1.0])
        fl, fo, _ = pymap3d.enu2geodetic(-n1 / h * c, e1 / h * c, 0.0, la, lo, 0.0)
        out.append((float(fl), float(fo), d[i] + f * (d[i + 1] - d[i]), int(i)))
    return out


def flat_project(g, lat, lon, i):
    """The former match: map and fix in the route's one local projection, nearest point on segment i."""
    plat, plon = route_polyline(g.route)
    x, y = g.projection.to_local(plat[i:i + 2], plon[i:i + 2])
    fx, fy = g.projection.to_local(lat, lon)
    dx, dy = x[1] - x[0], y[1] - y[0]
    t = np.clip(((fx - x[0]) * dx + (fy - y[0]) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
    cross = np.hypot(fx - x[0] - t * dx, fy - y[0] - t * dy)
    return g.seg_d0[i] + t * g.seg_dd[i], cross, np.hypot(dx, dy)


def errors(name, n=300):
    """Max along-route [m] and cross-track [m] error of both matches, and the flat scale error [-]."""
    route = load_route(name)
    g = RouteGeometry(route)
    ell_s, ell_c, flat_s, flat_c, scale = [], [], [], [], []
    for lat, lon, s_true, i in fixes_beside_the_road(route, n):
        s, cross = g.project(lat, lon, i, i + 1)
        ell_s.append(abs(s[0] - s_true))
        ell_c.append(abs(cross[0] - 20.0))
        fs, fc, flat_len = flat_project(g, lat, lon, i)
        flat_s.append(abs(fs - s_true))
        flat_c.append(abs(fc - 20.0))
        scale.append(abs(flat_len * g.stretch[i] / g.seg_dd[i] - 1.0))
    table = {'ellipsoid_along_m': ell_s, 'ellipsoid_cross_m': ell_c, 'flat_along_m': flat_s, 'flat_cross_m': flat_c,
             'flat_scale': scale}
    return {k: float(np.max(v)) for k, v in table.items()}


@pytest.mark.parametrize('name', bundled_routes())
def test_a_fix_beside_the_road_matches_its_true_distance_on_every_bundled_route(name):
    e = errors(name)
    assert e['ellipsoid_along_m'] < 1e-3 and e['ellipsoid_cross_m'] < 1e-3     # millimetres on every route
    if name.startswith('sodertalje'):
        # the long Swedish routes: the flat projection's scale is off by more than 0.1 % there
        assert e['flat_scale'] > 1e-3 and e['flat_cross_m'] > 0.02


def test_the_matcher_reports_the_ellipsoid_cross_track_distance():
    from aux_predictor.map_matching import MapMatcher
    route = load_route('sodertalje_gothenburg')
    fixes = fixes_beside_the_road(route, n=40, offset_m=20.0, seed=3)
    lat, lon, s_true, _ = min(fixes, key=lambda f: f[2])
    m = MapMatcher(route)
    r = m.update_fix(0.0, lat, lon)
    assert r.accepted and r.cross_track_m == pytest.approx(20.0, abs=1e-3)
    assert r.candidate_distance_m == pytest.approx(s_true, abs=1e-3)


if __name__ == '__main__':
    for n in bundled_routes():
        e = errors(n, 1000)
        print(f"{n:24s} ellipsoid: along {1e3 * e['ellipsoid_along_m']:.3f} mm, "
              f"cross {1e3 * e['ellipsoid_cross_m']:.3f} mm"
              f"; flat: scale {100 * e['flat_scale']:.3f} %, along {100 * e['flat_along_m']:.1f} cm, "
              f"cross {100 * e['flat_cross_m']:.1f} cm")
