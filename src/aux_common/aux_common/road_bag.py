"""
Road bags: one writer and one reader of the rosbag2 (MCAP) bags the graph is driven with.

A road bag holds what the vehicle's sensors and the digital map give the stack, one message per
topic per time step, log time = header stamp (TOPICS.md):

* ``/clock`` (rosgraph_msgs/msg/Clock)
* ``vehicle/state`` (aux_msgs/msg/VehicleState): the trace row
* ``vehicle/external_variables`` (aux_msgs/msg/ExternalVariables): v1..v4 and delta of the trace
* ``gps/fix`` (sensor_msgs/msg/NavSatFix): position interpolated exactly (no noise) from the route
  coordinates at the trace's distance; altitude = road altitude
* ``route/profile`` (aux_msgs/msg/RouteProfile): the whole route, latched, written once at t = 0

:func:`write_road_bag` takes a route and a vehicle trace (it does not simulate: the truck's
``make_road_bag`` does that), :func:`read_road_bag` gives back a :class:`RoadBag` (route, trace,
stamps, GPS fixes). Stamps start at a fixed epoch (``EPOCH_S``), so a bag is a deterministic function
of its route and trace. A route without coordinates (the VECTO cycle) gets a plausible synthetic
polyline (:func:`route_coordinates`), used in both the GPS fixes and the profile so that map matching
stays consistent. Pure Python: no rclpy.
"""
from __future__ import annotations

import dataclasses
import pathlib

import numpy as np

from aux_common.bagio import BagError, BagWriter, check_finite_columns, make_header, read_messages, stamp_ns
from aux_common.signals import external_variables, Route, route_at, TRACE_FIELDS, VehicleTrace
from aux_common.topics import relative

EPOCH_S = 1_700_000_000  # [s] stamp of t = 0 in every road bag (fixed: deterministic bags)
EARTH_RADIUS_M = 6_371_000.0
SYNTHETIC_ORIGIN_DEG = (47.0707, 15.4395)  # Graz (VECTO's home, TU Graz): start of synthetic polylines


def route_coordinates(route: Route) -> tuple[np.ndarray, np.ndarray]:
    """
    (latitude, longitude) [deg] per route row: the route's own, else a synthetic polyline.

    Synthetic: from SYNTHETIC_ORIGIN_DEG eastwards with a heading that meanders +/-30 deg over
    40 km, integrated over distance on a local sphere (scipy cumulative_trapezoid).
    """
    if route.latitude_deg is not None and route.longitude_deg is not None:
        return np.asarray(route.latitude_deg, dtype=float), np.asarray(route.longitude_deg, dtype=float)
    from scipy.integrate import cumulative_trapezoid   # here: the bag readers (nodes) need no scipy
    s = route.distance_m
    heading = np.deg2rad(90.0 + 30.0 * np.sin(2.0 * np.pi * s / 40_000.0))
    north = cumulative_trapezoid(np.cos(heading), s, initial=0.0)
    east = cumulative_trapezoid(np.sin(heading), s, initial=0.0)
    lat0, lon0 = SYNTHETIC_ORIGIN_DEG
    lat = lat0 + np.rad2deg(north / EARTH_RADIUS_M)
    lon = lon0 + np.rad2deg(east / (EARTH_RADIUS_M * np.cos(np.deg2rad(lat))))
    return lat, lon


def _time_msg(store, t_ns):
    return store.types['builtin_interfaces/msg/Time'](sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def write_road_bag(route: Route, trace: VehicleTrace, output_dir, overwrite: bool = False) -> dict:
    """Write the road bag of a route driven as ``trace``; returns a summary dict."""
    tr = trace
    lat_route, lon_route = route_coordinates(route)
    where = route_at(route, tr.distance_m)
    lat = np.interp(tr.distance_m, route.distance_m, lat_route)
    lon = np.interp(tr.distance_m, route.distance_m, lon_route)
    alt = where['altitude_m']
    v, delta = external_variables(tr)
    stamps_ns = EPOCH_S * 1_000_000_000 + np.rint(tr.time_s * 1e9).astype(np.int64)
    with BagWriter(output_dir, overwrite=overwrite) as bag:
        store = bag.store
        T = store.types
        bag.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        bag.add_topic('vehicle/state', 'aux_msgs/msg/VehicleState')
        bag.add_topic('vehicle/external_variables', 'aux_msgs/msg/ExternalVariables')
        bag.add_topic('gps/fix', 'sensor_msgs/msg/NavSatFix')
        bag.add_topic('route/profile', 'aux_msgs/msg/RouteProfile', latched=True)
        t0 = int(stamps_ns[0])
        profile = T['aux_msgs/msg/RouteProfile'](
            header=make_header(store, t0, 'map'), name=route.name,
            distance_m=np.ascontiguousarray(route.distance_m, dtype=np.float64),
            altitude_m=np.ascontiguousarray(route.altitude_m, dtype=np.float64),
            grade=np.ascontiguousarray(route.grade, dtype=np.float64),
            speed_limit_mps=np.ascontiguousarray(route.speed_limit_mps, dtype=np.float64),
            stop_duration_s=np.ascontiguousarray(route.stop_duration_s, dtype=np.float64),
            latitude_deg=np.ascontiguousarray(lat_route, dtype=np.float64),
            longitude_deg=np.ascontiguousarray(lon_route, dtype=np.float64))
        bag.write('route/profile', t0, profile)
        Clock, State, Ext = (T['rosgraph_msgs/msg/Clock'], T['aux_msgs/msg/VehicleState'],
                             T['aux_msgs/msg/ExternalVariables'])
        Fix, Status = T['sensor_msgs/msg/NavSatFix'], T['sensor_msgs/msg/NavSatStatus']
        status = Status(status=Status.STATUS_FIX, service=Status.SERVICE_GPS)
        covariance = np.zeros(9, dtype=np.float64)
        cols = {name: np.asarray(getattr(tr, name)).tolist() for name in (
            'time_s', 'distance_m', 'speed_mps', 'acceleration_mps2', 'grade', 'altitude_m', 'gear',
            'engine_speed_rad_per_s', 'engine_torque_nm', 'fuel_rate_kg_per_s', 'fuel_injected', 'drive_power_w',
            'retarder_power_w', 'engine_heat_to_coolant_w', 'retarder_heat_w', 'charge_air_heat_w',
            'ambient_temp_degc')}
        vl, dl = v.tolist(), delta.tolist()
        latl, lonl, altl = lat.tolist(), lon.tolist(), alt.tolist()
        for k, t_ns in enumerate(stamps_ns.tolist()):
            header = make_header(store, t_ns, 'base_link')
            bag.write('/clock', t_ns, Clock(clock=_time_msg(store, t_ns)))
            bag.write('vehicle/state', t_ns, State(
                header=header, time_s=cols['time_s'][k], distance_m=cols['distance_m'][k],
                speed_mps=cols['speed_mps'][k], acceleration_mps2=cols['acceleration_mps2'][k],
                grade=cols['grade'][k], altitude_m=cols['altitude_m'][k],
                gear=int(cols['gear'][k]), engine_speed_rad_per_s=cols['engine_speed_rad_per_s'][k],
                engine_torque_nm=cols['engine_torque_nm'][k], fuel_rate_kg_per_s=cols['fuel_rate_kg_per_s'][k],
                fuel_injected=bool(cols['fuel_injected'][k]), drive_power_w=cols['drive_power_w'][k],
                retarder_power_w=cols['retarder_power_w'][k],
                engine_heat_to_coolant_w=cols['engine_heat_to_coolant_w'][k],
                retarder_heat_w=cols['retarder_heat_w'][k], charge_air_heat_w=cols['charge_air_heat_w'][k],
                electrical_load_w=vl[k][3],
                ambient_temp_degc=cols['ambient_temp_degc'][k]))
            bag.write('vehicle/external_variables', t_ns, Ext(
                header=header, v1_heat_to_coolant_w=vl[k][0], v2_charge_air_heat_w=vl[k][1],
                v3_vehicle_speed_mps=vl[k][2], v4_electrical_load_w=vl[k][3], fuel_injected=bool(dl[k]),
                ambient_temp_degc=cols['ambient_temp_degc'][k]))
            bag.write('gps/fix', t_ns, Fix(
                header=make_header(store, t_ns, 'gps'), status=status, latitude=latl[k], longitude=lonl[k],
                altitude=altl[k],
                position_covariance=covariance, position_covariance_type=Fix.COVARIANCE_TYPE_UNKNOWN))
        counts = {relative(topic): n for topic, n in bag.counts.items()}   # by graph name, as before
    return {'route': route.name, 'output': str(output_dir), 'steps': len(tr), 'duration_s': float(len(tr) * tr.dt_s),
            'distance_km': float(tr.distance_m[-1] / 1e3), 'messages': counts}


class RouteProfileError(ValueError):
    """A route/profile message (RouteProfile.msg arrays) that is not a usable route."""


def route_from_profile(name: str, distance_m, altitude_m, grade, speed_limit_mps, stop_duration_s,
                       latitude_deg=(), longitude_deg=()) -> Route:
    """A Route from RouteProfile.msg's arrays, checked; raises RouteProfileError naming the field."""
    arrays = {}
    for field, value in (('distance_m', distance_m), ('altitude_m', altitude_m), ('grade', grade),
                         ('speed_limit_mps', speed_limit_mps), ('stop_duration_s', stop_duration_s)):
        a = np.asarray(value, dtype=float)
        if a.ndim != 1:
            raise RouteProfileError(f'route profile {name!r}: {field} must be 1-D')
        arrays[field] = a
    n = len(arrays['distance_m'])
    if n < 2:
        raise RouteProfileError(f'route profile {name!r}: needs at least 2 points, has {n}')
    for field, a in arrays.items():
        if len(a) != n:
            raise RouteProfileError(f'route profile {name!r}: {field} has {len(a)} points, distance_m has {n}')
        if not np.all(np.isfinite(a)):
            raise RouteProfileError(f'route profile {name!r}: {field} has non-finite values')
    d = arrays['distance_m']
    if d[0] != 0.0 or np.any(np.diff(d) <= 0.0):
        raise RouteProfileError(f'route profile {name!r}: distance_m must start at 0 and increase strictly')
    if np.any(arrays['speed_limit_mps'] <= 0.0):
        raise RouteProfileError(f'route profile {name!r}: speed_limit_mps must be > 0')
    if np.any(arrays['stop_duration_s'] < 0.0):
        raise RouteProfileError(f'route profile {name!r}: stop_duration_s must be >= 0')
    lat = np.asarray(latitude_deg, dtype=float)
    lon = np.asarray(longitude_deg, dtype=float)
    if lat.size == 0 and lon.size == 0:
        lat = lon = None
    elif lat.shape != (n,) or lon.shape != (n,):
        raise RouteProfileError(f'route profile {name!r}: latitude_deg/longitude_deg have {lat.size}/{lon.size} '
                                f'points, distance_m has {n} (give both or neither)')
    return Route(name, d, arrays['altitude_m'], arrays['grade'], arrays['speed_limit_mps'],
                 arrays['stop_duration_s'], lat, lon, provenance='route profile message')


# VehicleState fields copied into the trace (the trace's own names); brake power is not in the message.
_STATE_FIELDS = tuple(f for f in TRACE_FIELDS if f not in ('brake_power_w', 'electrical_load_w'))
# Fields that may be NaN ("not given": a logged drive without engine signals); the plant's inputs,
# time and position may not. Infinity is refused everywhere.
UNKNOWN_ALLOWED = ('altitude_m', 'grade', 'acceleration_mps2', 'engine_torque_nm', 'fuel_rate_kg_per_s',
                   'drive_power_w', 'retarder_power_w', 'electrical_load_w')


@dataclasses.dataclass(frozen=True)
class RoadBag:
    """What a road bag holds, read back."""

    path: pathlib.Path
    route: Route | None                  # from route/profile, None when the bag has none
    trace: VehicleTrace                  # vehicle/state (time_s from VehicleState.time_s), v4 from
    #                                      vehicle/external_variables at the same stamp (NaN without)
    stamps_ns: np.ndarray                # header stamp of each vehicle state [ns]
    fix_time_s: np.ndarray               # [s] route time of each GPS fix (from the stamps)
    fix_latitude_deg: np.ndarray
    fix_longitude_deg: np.ndarray
    stamp_offset_s: float                # header stamp [s] = route time [s] + stamp_offset_s

    @property
    def name(self) -> str:
        return self.trace.route_name


def read_vehicle_topics(path, topics=None) -> tuple[list, dict[int, float], list[tuple[float, float, float]], object]:
    """
    The vehicle topics of a bag as stored, unchecked; BagError for a bag that cannot be read.

    Returns (vehicle/state messages, v4 of vehicle/external_variables by header stamp [ns], GPS fixes
    with a fix as (stamp [s], latitude, longitude), the route/profile message or None). ``topics``:
    read only these (bagio.read_messages).
    """
    states, loads, fixes, profile = [], {}, [], None
    for topic, _, msg in read_messages(path, topics):
        topic = topic.lstrip('/')
        if topic == 'vehicle/state':
            states.append(msg)
        elif topic == 'vehicle/external_variables':
            loads[stamp_ns(msg)] = msg.v4_electrical_load_w
        elif topic == 'route/profile':
            profile = msg
        elif topic == 'gps/fix' and int(msg.status.status) >= 0:
            fixes.append((stamp_ns(msg) * 1e-9, float(msg.latitude), float(msg.longitude)))
    return states, loads, fixes, profile


def _route(path, profile):
    """The route of a route/profile message (None for None); BagError naming the bag for a bad profile."""
    if profile is None:
        return None
    try:
        return route_from_profile(profile.name, profile.distance_m, profile.altitude_m, profile.grade,
                                  profile.speed_limit_mps, profile.stop_duration_s, profile.latitude_deg,
                                  profile.longitude_deg)
    except RouteProfileError as exc:
        raise BagError(f'{path}: {exc}') from None


def read_route_profile(path):
    """
    The route of a road bag's route/profile message, read alone (None when the bag has none).

    The same route as ``read_road_bag(path).route``, without decoding the vehicle states and fixes; BagError
    for a bag that cannot be read or a bad profile.
    """
    path = pathlib.Path(path)
    return _route(path, read_vehicle_topics(path, ['route/profile'])[3])


def read_road_bag(path, require_route: bool = False, with_fixes: bool = True) -> RoadBag:
    """
    The route profile, vehicle states (+ v4 from the external variables) and GPS fixes of a road bag.

    Raises BagError naming the bag and the problem: not a bag, no vehicle/state, stamps that do not
    increase, a NaN or infinite field, no route/profile when ``require_route``, a bad profile.
    ``with_fixes=False`` leaves gps/fix unread (empty fix arrays): a third less to decode.
    """
    path = pathlib.Path(path)
    topics = None if with_fixes else ['vehicle/state', 'vehicle/external_variables', 'route/profile']
    states, loads, fixes, profile = read_vehicle_topics(path, topics)
    if not states:
        raise BagError(f'{path}: no messages on vehicle/state (is this a road bag?)')
    if profile is None and require_route:
        raise BagError(f'{path}: no route/profile message')
    stamps = np.array([stamp_ns(m) for m in states], dtype=np.int64)
    if np.any(np.diff(stamps) <= 0):
        k = int(np.argmax(np.diff(stamps) <= 0)) + 1
        raise BagError(f'{path}: vehicle/state stamps do not increase (message {k})')
    cols = {}
    for field in _STATE_FIELDS:
        if field == 'fuel_injected':
            cols[field] = np.array([bool(m.fuel_injected) for m in states], dtype=float)
        else:
            cols[field] = np.array([getattr(m, field) for m in states], dtype=float)
    cols['electrical_load_w'] = np.array([loads.get(int(s), np.nan) for s in stamps], dtype=float)
    check_finite_columns(path, 'vehicle/state', cols, allow_nan=UNKNOWN_ALLOWED)
    route = _route(path, profile)
    name = route.name if route is not None and route.name else path.name
    trace = VehicleTrace(route_name=name, brake_power_w=np.full(len(states), np.nan), **cols)
    offset = float(np.median(stamps * 1e-9 - cols['time_s'])) if len(stamps) else 0.0
    fx = np.asarray(fixes, dtype=float).reshape(-1, 3)
    return RoadBag(path, route, trace, stamps, fx[:, 0] - offset, fx[:, 1], fx[:, 2], offset)
