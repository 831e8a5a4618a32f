"""Road bags: the vehicle simulation of a route written as a rosbag2 (MCAP) for the ROS graph.

Topics (TOPICS.md), one message per topic per time step, log time = header stamp:

* ``/clock`` (rosgraph_msgs/msg/Clock)
* ``vehicle/state`` (aux_msgs/msg/VehicleState): the trace row
* ``vehicle/external_variables`` (aux_msgs/msg/ExternalVariables): v1..v4 and delta of the trace
* ``gps/fix`` (sensor_msgs/msg/NavSatFix): position interpolated exactly (no noise) from the route
  coordinates at the trace's distance; altitude = road altitude
* ``route/profile`` (aux_msgs/msg/RouteProfile): the whole route, latched, written once at t = 0

Stamps start at a fixed epoch (``EPOCH_S``), so a bag is a deterministic function of the route,
the time step and the ambient temperature. A route without coordinates (the VECTO cycle) gets a
plausible synthetic polyline (:func:`route_coordinates`), used in both the GPS fixes and the
profile so that map matching stays consistent.

Command line (``ros2 run aux_plant make_road_bag``)::

    make_road_bag --route NAME_OR_FILE [--output DIR] [--ambient-temp-degc 20] [--dt-s 1] [--overwrite]
"""
from __future__ import annotations

import argparse
import math
import pathlib
import sys

import numpy as np
from scipy.integrate import cumulative_trapezoid

from aux_plant.bagio import BagError, BagWriter, make_header
from aux_plant.routes import RouteError, load_route, route_at
from aux_plant.trace import Route, VehicleTrace, external_variables
from aux_plant.vehicle import VehicleError, simulate_route

EPOCH_S = 1_700_000_000  # [s] stamp of t = 0 in every road bag (fixed: deterministic bags)
EARTH_RADIUS_M = 6_371_000.0
SYNTHETIC_ORIGIN_DEG = (47.0707, 15.4395)  # Graz (VECTO's home, TU Graz): start of synthetic polylines


def route_coordinates(route: Route) -> tuple[np.ndarray, np.ndarray]:
    """(latitude, longitude) [deg] per route row: the route's own, else a synthetic polyline.

    Synthetic: from SYNTHETIC_ORIGIN_DEG eastwards with a heading that meanders +/-30 deg over
    40 km, integrated over distance on a local sphere (scipy cumulative_trapezoid).
    """
    if route.latitude_deg is not None and route.longitude_deg is not None:
        return np.asarray(route.latitude_deg, dtype=float), np.asarray(route.longitude_deg, dtype=float)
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


def write_road_bag(route: Route, output_dir, trace: VehicleTrace | None = None, ambient_temp_degc: float = 20.0,
                   dt_s: float = 1.0, overwrite: bool = False) -> dict:
    """Simulate (unless a trace is given) and write the road bag; returns a summary dict."""
    tr = trace if trace is not None else simulate_route(route, dt_s=dt_s, ambient_temp_degc=ambient_temp_degc)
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
            latitude_deg=np.ascontiguousarray(lat_route, dtype=np.float64), longitude_deg=np.ascontiguousarray(lon_route, dtype=np.float64))
        bag.write('route/profile', t0, profile)
        Clock, State, Ext = T['rosgraph_msgs/msg/Clock'], T['aux_msgs/msg/VehicleState'], T['aux_msgs/msg/ExternalVariables']
        Fix, Status = T['sensor_msgs/msg/NavSatFix'], T['sensor_msgs/msg/NavSatStatus']
        status = Status(status=Status.STATUS_FIX, service=Status.SERVICE_GPS)
        covariance = np.zeros(9, dtype=np.float64)
        cols = {name: np.asarray(getattr(tr, name)).tolist() for name in (
            'time_s', 'distance_m', 'speed_mps', 'acceleration_mps2', 'grade', 'altitude_m', 'gear',
            'engine_speed_rad_per_s', 'engine_torque_nm', 'fuel_rate_kg_per_s', 'fuel_injected', 'drive_power_w',
            'retarder_power_w', 'engine_heat_to_coolant_w', 'retarder_heat_w', 'charge_air_heat_w', 'ambient_temp_degc')}
        vl, dl = v.tolist(), delta.tolist()
        latl, lonl, altl = lat.tolist(), lon.tolist(), alt.tolist()
        for k, t_ns in enumerate(stamps_ns.tolist()):
            header = make_header(store, t_ns, 'base_link')
            bag.write('/clock', t_ns, Clock(clock=_time_msg(store, t_ns)))
            bag.write('vehicle/state', t_ns, State(
                header=header, time_s=cols['time_s'][k], distance_m=cols['distance_m'][k], speed_mps=cols['speed_mps'][k],
                acceleration_mps2=cols['acceleration_mps2'][k], grade=cols['grade'][k], altitude_m=cols['altitude_m'][k],
                gear=int(cols['gear'][k]), engine_speed_rad_per_s=cols['engine_speed_rad_per_s'][k],
                engine_torque_nm=cols['engine_torque_nm'][k], fuel_rate_kg_per_s=cols['fuel_rate_kg_per_s'][k],
                fuel_injected=bool(cols['fuel_injected'][k]), drive_power_w=cols['drive_power_w'][k],
                retarder_power_w=cols['retarder_power_w'][k], engine_heat_to_coolant_w=cols['engine_heat_to_coolant_w'][k],
                retarder_heat_w=cols['retarder_heat_w'][k], charge_air_heat_w=cols['charge_air_heat_w'][k],
                electrical_load_w=vl[k][3],
                ambient_temp_degc=cols['ambient_temp_degc'][k]))
            bag.write('vehicle/external_variables', t_ns, Ext(
                header=header, v1_heat_to_coolant_w=vl[k][0], v2_charge_air_heat_w=vl[k][1], v3_vehicle_speed_mps=vl[k][2],
                v4_electrical_load_w=vl[k][3], fuel_injected=bool(dl[k]), ambient_temp_degc=cols['ambient_temp_degc'][k]))
            bag.write('gps/fix', t_ns, Fix(
                header=make_header(store, t_ns, 'gps'), status=status, latitude=latl[k], longitude=lonl[k], altitude=altl[k],
                position_covariance=covariance, position_covariance_type=Fix.COVARIANCE_TYPE_UNKNOWN))
        counts = dict(bag.counts)
    return {'route': route.name, 'output': str(output_dir), 'steps': len(tr), 'duration_s': float(len(tr) * tr.dt_s),
            'distance_km': float(tr.distance_m[-1] / 1e3), 'messages': counts}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='make_road_bag', description='Simulate a route and write its road bag (rosbag2, MCAP).')
    p.add_argument('--route', required=True, help='bundled route name or a .vdri/.csv file')
    p.add_argument('--output', metavar='DIR', help='bag directory to create (default: bags/<route name>)')
    p.add_argument('--ambient-temp-degc', type=float, default=20.0, help='ambient air temperature [degC]')
    p.add_argument('--dt-s', type=float, default=1.0, help='time step [s]')
    p.add_argument('--overwrite', action='store_true', help='replace an existing bag directory')
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        route = load_route(args.route)
        out = pathlib.Path(args.output) if args.output else pathlib.Path('bags') / route.name
        summary = write_road_bag(route, out, ambient_temp_degc=args.ambient_temp_degc, dt_s=args.dt_s,
                                 overwrite=args.overwrite)
    except (RouteError, VehicleError, BagError, ValueError) as exc:
        print(f'make_road_bag: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:
        print(f'make_road_bag: {exc.filename}: {exc.strerror}', file=sys.stderr)
        return 2
    print(f"{summary['output']}: {summary['route']}, {summary['distance_km']:.1f} km, {summary['steps']} steps, "
          + ', '.join(f'{k} {n}' for k, n in summary['messages'].items()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
