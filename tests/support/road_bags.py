"""
The one writer of valid synthetic road bags for tests.

Every case here is a :class:`~aux_common.signals.Route` and a :class:`~aux_common.signals.VehicleTrace` written by the
production writer, :func:`aux_common.road_bag.write_road_bag`, so a test bag has every topic, stamp and QoS a bundled
bag has (``/clock``, ``vehicle/state``, ``vehicle/external_variables``, ``gps/fix``, latched ``route/profile``). Bags
that are malformed or special on purpose are hand-built where that is the point (``support.bad_inputs``).

* :func:`short_hill_route`: about 15 minutes of driving (flat, a 4 % climb, a 5 % descent where the
  retarder works, flat), driven by the truck's own simulation (:func:`write_short_hill_bag`): the
  graph and fault tests;
* :func:`plumbing_trace`: a few minutes of smooth made-up signals with coasting phases (no simulation):
  the player and recorder tests;
* :func:`external_series_trace`: a trace whose external variables are a given ``ExternalSeries``
  (e.g. ``aux_controller.scenarios.route_profile``): the controller's closed-loop tests;
* :func:`vehicle_trace`: any other trace from its columns (the rest filled with plausible values).
"""
from __future__ import annotations

import math

import numpy as np

from aux_common.road_bag import write_road_bag
from aux_common.signals import ExternalSeries, Route, TRACE_FIELDS, VehicleTrace

# Columns a trace gets when a case does not give them (a truck cruising on a flat road).
_DEFAULTS = {'speed_mps': 20.0, 'acceleration_mps2': 0.0, 'grade': 0.0, 'altitude_m': 100.0, 'gear': 12.0,
             'engine_speed_rad_per_s': 130.0, 'engine_torque_nm': 1500.0, 'fuel_rate_kg_per_s': 0.012,
             'fuel_injected': 1.0, 'drive_power_w': 150e3, 'retarder_power_w': 0.0, 'brake_power_w': 0.0,
             'engine_heat_to_coolant_w': 60e3, 'retarder_heat_w': 0.0, 'charge_air_heat_w': 20e3,
             'ambient_temp_degc': 20.0, 'electrical_load_w': 1200.0}


def vehicle_trace(time_s, name: str = 'synthetic', **columns) -> VehicleTrace:
    """
    A VehicleTrace on ``time_s`` from the given columns (arrays or scalars).

    The distance defaults to the integral of the speed, the other columns to ``_DEFAULTS``.
    """
    t = np.asarray(time_s, dtype=float)
    unknown = set(columns) - set(TRACE_FIELDS)
    if unknown:
        raise KeyError(f'not trace fields: {sorted(unknown)}')
    cols = {f: np.broadcast_to(np.asarray(columns.get(f, _DEFAULTS.get(f, 0.0)), dtype=float), t.shape).copy()
            for f in TRACE_FIELDS if f not in ('time_s', 'distance_m')}
    if 'distance_m' in columns:
        cols['distance_m'] = np.broadcast_to(np.asarray(columns['distance_m'], dtype=float), t.shape).copy()
    else:
        dt = np.diff(t, prepend=t[0])
        cols['distance_m'] = np.cumsum(cols['speed_mps'] * dt)
    return VehicleTrace(route_name=name, time_s=t, **cols)


def flat_route(length_m: float, name: str = 'synthetic', step_m: float = 100.0, speed_limit_mps: float = 25.0,
               coordinates=None) -> Route:
    """
    A flat road of at least ``length_m``.

    ``coordinates`` = (lat0, lon0) lays it out northwards from there, None leaves it without coordinates (the writer
    then makes its synthetic polyline).
    """
    d = np.arange(0.0, length_m + step_m, step_m)
    n = d.size
    lat = lon = None
    if coordinates is not None:
        lat = coordinates[0] + d / 111e3
        lon = np.full(n, float(coordinates[1]))
    return Route(name=name, distance_m=d, altitude_m=np.full(n, 100.0), grade=np.zeros(n),
                 speed_limit_mps=np.full(n, float(speed_limit_mps)), stop_duration_s=np.zeros(n),
                 latitude_deg=lat, longitude_deg=lon, provenance='synthetic test route (tests/support/road_bags.py)')


def write(path, route: Route, trace: VehicleTrace, overwrite: bool = False) -> dict:
    """Write the road bag of ``route`` driven as ``trace`` (the production writer); its summary."""
    return write_road_bag(route, trace, path, overwrite=overwrite)


# ------------------------------------------------------------------------------------------------
# The cases

def short_hill_route(length_m: float = 20000.0) -> Route:
    """A flat start, a 4 % climb (2-6 km), flat, a 5 % descent (8-12 km), flat again; 80 km/h."""
    d = np.arange(0.0, length_m, 100.0)
    grade = np.where((d >= 2000) & (d < 6000), 0.04, np.where((d >= 8000) & (d < 12000), -0.05, 0.0))
    alt = 200.0 + np.concatenate([[0.0], np.cumsum(grade[:-1] * 100.0)])
    lat = 50.35 + d / 111_000.0
    lon = np.full(d.size, 7.6) + 0.002 * np.sin(d / 2000.0)
    return Route(name='short_hill', distance_m=d, altitude_m=alt, grade=grade,
                 speed_limit_mps=np.full(d.size, 80 / 3.6), stop_duration_s=np.zeros(d.size),
                 latitude_deg=lat, longitude_deg=lon, provenance='synthetic test route (tests/support/road_bags.py)')


def write_short_hill_bag(path, length_m: float = 20000.0):
    """The short hill driven by the truck's simulation (aux_truck.simulation), as a road bag; the path."""
    from aux_truck.simulation import simulate_route
    route = short_hill_route(length_m)
    write(path, route, simulate_route(route))
    return path


def plumbing_trace(n_steps: int = 60, dt_s: float = 1.0) -> VehicleTrace:
    """
    Smooth made-up signals for plumbing tests.

    Speed about 20 m/s, heat varying, fuel cut for 5 of every 20 steps (the retarder takes the heat then).
    """
    k = np.arange(n_steps)
    injected = (k % 20) < 15
    heat = 60e3 + 20e3 * np.sin(k / 7)
    return vehicle_trace(
        k * dt_s, name='plumbing', speed_mps=20.0 + np.sin(k / 10), grade=0.02, altitude_m=100 + 0.4 * k,
        engine_torque_nm=np.where(injected, 1500.0, -100.0), fuel_rate_kg_per_s=np.where(injected, 0.012, 0.0),
        fuel_injected=injected, drive_power_w=np.where(injected, 150e3, -20e3),
        retarder_power_w=np.where(injected, 0.0, 50e3), engine_heat_to_coolant_w=np.where(injected, heat, 5e3),
        retarder_heat_w=np.where(injected, 0.0, 50e3), charge_air_heat_w=np.where(injected, 25e3, 0.0))


def write_plumbing_bag(path, n_steps: int = 60, dt_s: float = 1.0) -> dict:
    """
    The plumbing trace on a flat road with coordinates, as a road bag.

    The writer's summary (``summary['messages']``: messages per topic).
    """
    trace = plumbing_trace(n_steps, dt_s)
    return write(path, flat_route(float(trace.distance_m[-1]), 'plumbing', coordinates=(50.0, 7.0)), trace)


def external_series_trace(series: ExternalSeries, name: str = 'external_series', step_s: float = 1.0) -> VehicleTrace:
    """
    A trace whose external variables (``aux_common.signals.external_variables``) are ``series``.

    The v1 column is engine heat while fuel is injected and retarder heat while not; engine speed 1200 rpm
    (1500 below 20 m/s, on climbs); torque, fuel rate and drive power unknown (NaN).
    """
    v = np.asarray(series.v, dtype=float)
    fuel = np.asarray(series.delta, dtype=float) > 0.5
    n = len(series)
    rpm = np.where(v[:, 2] < 20, 1500.0, 1200.0)
    return vehicle_trace(
        np.arange(n) * step_s, name=name, speed_mps=v[:, 2], grade=0.0, altitude_m=0.0,
        engine_speed_rad_per_s=rpm * 2 * math.pi / 60, engine_torque_nm=math.nan, fuel_rate_kg_per_s=math.nan,
        fuel_injected=fuel, drive_power_w=math.nan, retarder_power_w=np.where(fuel, 0.0, v[:, 0]),
        engine_heat_to_coolant_w=np.where(fuel, v[:, 0], 0.0), retarder_heat_w=np.where(fuel, 0.0, v[:, 0]),
        charge_air_heat_w=v[:, 1], ambient_temp_degc=series.ambient_degc, electrical_load_w=v[:, 3])


def write_external_series_bag(path, series: ExternalSeries, name: str = 'external_series'):
    """The trace of ``series`` on a flat road without coordinates, as a road bag; the path."""
    trace = external_series_trace(series, name)
    write(path, flat_route(float(trace.distance_m[-1]), name), trace)
    return path


def copy_bag(src, dst, edit=None, drop_topics=()):
    """
    A special bag made from a valid one.

    ``src`` copied to ``dst`` without the topics ``drop_topics`` and with each message passed through ``edit(topic, k,
    msg)`` (k: its index on the topic; the message deserialized, changed in place) when ``edit`` is given. Topics,
    types, latching and log times are kept. Returns dst.
    """
    import pathlib

    from rosbags.highlevel import AnyReader

    from aux_common.bagio import BagWriter, typestore
    from aux_common.topics import relative
    counts = {}
    with AnyReader([pathlib.Path(src)], default_typestore=typestore()) as reader, BagWriter(dst) as out:
        # topics by their graph names ('gps/fix'), whether the bag stores them qualified or not
        conns = [c for c in reader.connections if relative(c.topic) not in drop_topics]
        for c in conns:
            latched = any(getattr(q, 'durability', None) is not None and q.durability.name == 'TRANSIENT_LOCAL'
                          for q in (c.ext.offered_qos_profiles or []))
            out.add_topic(c.topic, c.msgtype, latched=latched)
        for conn, t_ns, raw in reader.messages(connections=conns):
            k = counts.get(conn.topic, 0)
            counts[conn.topic] = k + 1
            if edit is None:
                out.write_raw(conn.topic, t_ns, bytes(raw))
            else:
                msg = reader.deserialize(raw, conn.msgtype)
                edit(relative(conn.topic), k, msg)
                out.write(conn.topic, t_ns, msg)
    return dst
