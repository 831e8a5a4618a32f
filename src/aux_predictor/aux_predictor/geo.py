"""
WGS84 coordinates, the route's polyline on the ground, and matching a fix onto it on the ellipsoid.

``RouteGeometry`` projects a GPS fix onto the route in the tangent plane at the fix (ECEF vertices,
pymap3d), exact near the fix; the along-route distance is always the route's own ``distance_m``.
``LocalProjection`` is a local equirectangular plane about a reference point (plots, the
evaluation, ``position_at_distance``):

    east_m  = (lon - lon0) * N0 * cos(lat0)
    north_m = (lat - lat0) * M0

with the WGS84 radii of curvature at lat0; its scale error reaches 2 % on the bundled routes, which
is why matching does not use it (doc/predictor.md, section 1). Routes without coordinates get a
synthetic polyline (``route_polyline`` -> ``synthetic_polyline``), the same one the road bags are
made with (aux_common.road_bag.route_coordinates), so the GPS fixes in the bags and the map agree.
"""
from __future__ import annotations

import bisect
import dataclasses
import math

import numpy as np

from aux_common.signals import Route

# WGS84 ellipsoid (NIMA TR8350.2, table 3.1): semi-major axis and flattening.
WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


class GeoError(ValueError):
    """Coordinates or a route geometry that cannot be used; the message names the input."""


def radii_of_curvature_m(lat_deg: float) -> tuple[float, float]:
    """(meridional M, prime-vertical N) radii of curvature of WGS84 at latitude lat_deg [m]."""
    s = math.sin(math.radians(lat_deg))
    w = math.sqrt(1.0 - WGS84_E2 * s * s)
    return WGS84_A_M * (1.0 - WGS84_E2) / w ** 3, WGS84_A_M / w


@dataclasses.dataclass(frozen=True)
class LocalProjection:
    """Equirectangular local tangent plane about (ref_lat_deg, ref_lon_deg); see the module doc."""

    ref_lat_deg: float
    ref_lon_deg: float

    def __post_init__(self):
        if not (math.isfinite(self.ref_lat_deg) and -89.0 <= self.ref_lat_deg <= 89.0):
            raise GeoError(f'ref_lat_deg must be finite within [-89, 89] deg, got {self.ref_lat_deg}')
        if not (math.isfinite(self.ref_lon_deg) and -180.0 <= self.ref_lon_deg <= 180.0):
            raise GeoError(f'ref_lon_deg must be finite within [-180, 180] deg, got {self.ref_lon_deg}')

    @property
    def m_per_rad(self) -> tuple[float, float]:
        """(east metres per radian of longitude, north metres per radian of latitude) at the reference."""
        m0, n0 = radii_of_curvature_m(self.ref_lat_deg)
        return n0 * math.cos(math.radians(self.ref_lat_deg)), m0

    def to_local(self, lat_deg, lon_deg) -> tuple[np.ndarray, np.ndarray]:
        """WGS84 degrees -> (east_m, north_m); arrays or scalars, NaN propagates."""
        ke, kn = self.m_per_rad
        dlon = (np.asarray(lon_deg, dtype=float) - self.ref_lon_deg + 180.0) % 360.0 - 180.0
        return (np.radians(dlon) * ke,
                np.radians(np.asarray(lat_deg, dtype=float) - self.ref_lat_deg) * kn)

    def to_wgs84(self, east_m, north_m) -> tuple[np.ndarray, np.ndarray]:
        """(east_m, north_m) -> WGS84 (lat_deg, lon_deg); the exact inverse of ``to_local``."""
        ke, kn = self.m_per_rad
        lat = self.ref_lat_deg + np.degrees(np.asarray(north_m, dtype=float) / kn)
        lon = self.ref_lon_deg + np.degrees(np.asarray(east_m, dtype=float) / ke)
        return lat, (lon + 180.0) % 360.0 - 180.0

    @classmethod
    def about(cls, lat_deg: np.ndarray, lon_deg: np.ndarray) -> 'LocalProjection':
        """A projection centred on the bounding box of the given points (keeps the scale error smallest)."""
        lat = np.asarray(lat_deg, dtype=float)
        lon = np.asarray(lon_deg, dtype=float)
        return cls(float(0.5 * (lat.min() + lat.max())), float(0.5 * (lon.min() + lon.max())))


def _validate_route_geometry(route: Route) -> None:
    d = np.asarray(route.distance_m, dtype=float)
    if d.ndim != 1 or len(d) < 2:
        raise GeoError(f'route {route.name!r}: distance_m needs at least 2 points, got {d.size}')
    if not np.all(np.isfinite(d)):
        raise GeoError(f'route {route.name!r}: distance_m has non-finite values')
    if np.any(np.diff(d) <= 0.0):
        raise GeoError(f'route {route.name!r}: distance_m is not strictly increasing')


def synthetic_polyline(route: Route) -> tuple[np.ndarray, np.ndarray]:
    """
    The synthetic road of a route without coordinates: aux_common.road_bag.route_coordinates.
    The one the road bags' GPS fixes and route profiles are made with (one implementation in the base
    package, so map and bags agree): eastwards from Graz, heading meandering +-30 deg over 40 km,
    lengths equal to the route's distances.
    """
    _validate_route_geometry(route)
    from aux_common.road_bag import route_coordinates
    plain = dataclasses.replace(route, latitude_deg=None, longitude_deg=None)
    return route_coordinates(plain)


def route_polyline(route: Route) -> tuple[np.ndarray, np.ndarray]:
    """
    (lat_deg, lon_deg) of the route, one vertex per route point (aligned with route.distance_m).

    The route's own coordinates when it has them (validated: finite, same length as distance_m),
    else ``synthetic_polyline(route)``. Use this everywhere a route needs a ground geometry
    (map matching, GPS fixes in road bags) so that all agree.
    """
    _validate_route_geometry(route)
    n = len(route.distance_m)
    if route.latitude_deg is None or route.longitude_deg is None \
            or len(route.latitude_deg) == 0 or len(route.longitude_deg) == 0:
        return synthetic_polyline(route)
    lat = np.asarray(route.latitude_deg, dtype=float)
    lon = np.asarray(route.longitude_deg, dtype=float)
    if lat.shape != (n,) or lon.shape != (n,):
        raise GeoError(f'route {route.name!r}: latitude_deg/longitude_deg have {lat.size}/{lon.size} '
                       f'points, distance_m has {n}')
    if not (np.all(np.isfinite(lat)) and np.all(np.isfinite(lon))):
        raise GeoError(f'route {route.name!r}: latitude_deg/longitude_deg have non-finite values')
    if np.any(np.abs(lat) > 89.0) or np.any(np.abs(lon) > 180.0):
        raise GeoError(f'route {route.name!r}: coordinates outside [-89, 89] x [-180, 180] deg')
    return lat, lon


def position_at_distance(route: Route, distance_m, polyline=None) -> tuple[np.ndarray, np.ndarray]:
    """
    WGS84 (lat_deg, lon_deg) of the road at the given distances along the route.

    Linear between the polyline's vertices in the route's local projection (the same geometry the
    map matcher uses); distances are clipped to [0, route length]. ``polyline`` may pass a
    precomputed ``route_polyline(route)``.
    """
    lat, lon = route_polyline(route) if polyline is None else polyline
    proj = LocalProjection.about(lat, lon)
    east, north = proj.to_local(lat, lon)
    d = np.asarray(route.distance_m, dtype=float)
    s = np.clip(np.asarray(distance_m, dtype=float), d[0], d[-1])
    return proj.to_wgs84(np.interp(s, d, east), np.interp(s, d, north))


class RouteGeometryError(GeoError):
    """A route that map matching cannot use; the message names the route and the problem."""


# Matcher states, in order of trust.


class RouteGeometry:
    """
    The route polyline for nearest-point projection of GPS fixes, on the WGS84 ellipsoid.

    The vertices are kept as ECEF coordinates (pymap3d). A fix is projected in the tangent plane
    at the fix itself (east/north of the vertices about the fix), so the distances near the fix are
    the ellipsoid's to a relative error of about (d / R)^2 / 2 at a distance d, not the global
    local projection's scale error (up to 2 % on the bundled routes; doc/predictor.md).
    ``projection`` (the route's LocalProjection) stays for plots and the evaluation.
    """

    def __init__(self, route: Route):
        import pymap3d
        try:
            lat, lon = route_polyline(route)
        except GeoError as exc:
            raise RouteGeometryError(str(exc)) from None
        self.route = route
        self.projection = LocalProjection.about(lat, lon)
        self.ecef = np.column_stack(pymap3d.geodetic2ecef(lat, lon, np.zeros_like(lat)))
        self.distance_m = np.asarray(route.distance_m, dtype=float)
        chord = np.diff(self.ecef, axis=0)
        length2 = np.einsum('ij,ij->i', chord, chord)        # the segment's ground length squared
        self.zero_length = length2 <= 1e-12
        self.seg_d0 = self.distance_m[:-1]
        self.seg_dd = np.diff(self.distance_m)
        # Route metres per ground metre on each segment: 1 for a consistent map (up to the grade's
        # cosine); a map whose coordinates are coarser than its distances stretches the GPS noise.
        ground_m = np.sqrt(np.where(self.zero_length, 1.0, length2))
        self.stretch = np.where(self.zero_length, 1.0, self.seg_dd / ground_m)
        # The same as Python lists, for the few segments of a search window (project_window, segment_range).
        self._ecef_rows = self.ecef.tolist()
        self._distance_list = self.distance_m.tolist()
        self._zero_list = self.zero_length.tolist()
        self.length_m = float(self.distance_m[-1])

    def local_xy(self, lat_deg: float, lon_deg: float, i0: int = 0, i1: int | None = None) -> np.ndarray:
        """East/north [m] of the vertices i0..i1 (inclusive of the segment ends) in the tangent plane at the fix."""
        import pymap3d
        lat0, lon0 = math.radians(lat_deg), math.radians(lon_deg)
        origin = np.asarray(pymap3d.geodetic2ecef(lat_deg, lon_deg, 0.0), dtype=float)
        rel = self.ecef[i0:(None if i1 is None else i1 + 1)] - origin
        sl, cl, so, co = math.sin(lat0), math.cos(lat0), math.sin(lon0), math.cos(lon0)
        east = -so * rel[:, 0] + co * rel[:, 1]
        north = -sl * co * rel[:, 0] - sl * so * rel[:, 1] + cl * rel[:, 2]
        return np.column_stack([east, north])

    def project(self, lat_deg: float, lon_deg: float, i0: int = 0, i1: int | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
        """
        Nearest-point projection of a fix onto segments [i0, i1): (distance along route, cross-track distance).

        Segment k of the result is segment i0 + k of the route. In the tangent plane at the fix
        (``local_xy``), where the fix is the origin.
        """
        n_seg = len(self.seg_d0)
        i1 = n_seg if i1 is None else i1
        xy = self.local_xy(lat_deg, lon_deg, i0, i1)
        start, delta = xy[:-1], np.diff(xy, axis=0)
        zero = self.zero_length[i0:i1]
        length2 = np.where(zero, 1.0, np.einsum('ij,ij->i', delta, delta))
        t = np.where(zero, 0.0, np.clip(-np.einsum('ij,ij->i', start, delta) / length2, 0.0, 1.0))
        offset = start + t[:, None] * delta
        cross = np.hypot(offset[:, 0], offset[:, 1])
        return self.seg_d0[i0:i1] + t * self.seg_dd[i0:i1], cross

    def project_window(self, lat_deg: float, lon_deg: float, i0: int, i1: int) -> tuple[list, list]:
        """
        ``project`` for the segments [i0, i1) of a search window, as lists.

        The same arithmetic in the same order on Python floats: a window holds a few segments, where
        NumPy's per-call cost dominates.
        """
        import pymap3d
        lat0, lon0 = math.radians(lat_deg), math.radians(lon_deg)
        ox, oy, oz = (float(c) for c in pymap3d.geodetic2ecef(lat_deg, lon_deg, 0.0))
        sl, cl, so, co = math.sin(lat0), math.cos(lat0), math.sin(lon0), math.cos(lon0)
        msl_co, sl_so = -sl * co, sl * so
        east, north = [], []
        for x, y, z in self._ecef_rows[i0:i1 + 1]:
            rx, ry, rz = x - ox, y - oy, z - oz
            east.append(-so * rx + co * ry)
            north.append(msl_co * rx - sl_so * ry + cl * rz)
        ts, offset_e, offset_n = [], [], []
        for k in range(i1 - i0):
            e0, n0 = east[k], north[k]
            de, dn = east[k + 1] - e0, north[k + 1] - n0
            if self._zero_list[i0 + k]:
                t = 0.0
            else:
                t = -(e0 * de + n0 * dn) / (de * de + dn * dn)
                t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            ts.append(t)
            offset_e.append(e0 + t * de)
            offset_n.append(n0 + t * dn)
        d = self._distance_list
        cand = [d[i0 + k] + t * (d[i0 + k + 1] - d[i0 + k]) for k, t in enumerate(ts)]
        return cand, np.hypot(offset_e, offset_n).tolist()

    def segment_range(self, lo_m: float, hi_m: float) -> tuple[int, int]:
        """Indices [i0, i1) of the segments overlapping [lo_m, hi_m]."""
        n_seg = len(self.seg_d0)
        if not (lo_m == lo_m and hi_m == hi_m):    # NaN: as NumPy sorts it (after everything)
            i0 = int(np.clip(np.searchsorted(self.distance_m, lo_m, side='right') - 1, 0, n_seg - 1))
            return i0, int(np.clip(np.searchsorted(self.distance_m, hi_m, side='left'), i0 + 1, n_seg))
        i0 = min(max(bisect.bisect_right(self._distance_list, lo_m) - 1, 0), n_seg - 1)
        i1 = min(max(bisect.bisect_left(self._distance_list, hi_m), i0 + 1), n_seg)
        return i0, i1
