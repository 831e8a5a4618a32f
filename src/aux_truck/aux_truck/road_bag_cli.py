"""
``ros2 run aux_truck make_road_bag``: drive a route with the truck's simulation and write its road bag.

    make_road_bag --route NAME_OR_FILE [--output DIR] [--ambient-temp-degc 20] [--dt-s 1] [--overwrite]

The bag (rosbag2, MCAP) is written by ``aux_common.road_bag.write_road_bag``; bad input ends the
program with one line on stderr and exit status 2.
"""
from __future__ import annotations

import argparse
import pathlib
import sys

from aux_common.bagio import BagError
from aux_common.road_bag import write_road_bag
from aux_truck.routes import load_route, RouteError
from aux_truck.simulation import simulate_route
from aux_truck.vehicle import VehicleError


def make_road_bag(route, output_dir, ambient_temp_degc: float = 20.0, dt_s: float = 1.0,
                  overwrite: bool = False) -> dict:
    """Simulate the route and write its road bag; returns the writer's summary."""
    trace = simulate_route(route, dt_s=dt_s, ambient_temp_degc=ambient_temp_degc)
    return write_road_bag(route, trace, output_dir, overwrite=overwrite)


def build_parser() -> argparse.ArgumentParser:
    from aux_common.cli import parser
    p = parser('aux_truck', 'make_road_bag', 'Simulate a route and write its road bag (rosbag2, MCAP).')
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
        summary = make_road_bag(route, out, ambient_temp_degc=args.ambient_temp_degc, dt_s=args.dt_s,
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
