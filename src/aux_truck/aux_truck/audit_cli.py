"""
``ros2 run aux_truck audit``: the fuel audit of one route, printed as the paper's Table 1.

    audit --route NAME_OR_FILE [--aux-set new|old|vecto|both] [--json FILE] [--figure FILE]
          [--ambient-temp-degc 20] [--per-auxiliary] [--compare-paper] [--compare-vecto]

``--route`` is a bundled route (koblenz_trier, sodertalje_gothenburg, sodertalje_norrkoping,
vecto_long_haul) or a .vdri / .csv file; ``both`` (the default) is the new and the old set.
``--compare-paper`` adds the paper's Table 1 beside ours, with the fuel per auxiliary work and the
fuel cut-off shares (for koblenz_trier and sodertalje_gothenburg, the paper's two routes);
``--compare-vecto`` puts each auxiliary beside VECTO's declaration value (meant for ``--aux-set vecto
--route vecto_long_haul``).
Bad input ends the program with one line on stderr and exit status 2.
"""
from __future__ import annotations

import argparse
import json
import sys

from aux_truck.audit import (audit_trace, AUX_SET_CHOICES, comparison_markdown, expand_aux_sets, paper_comparison,
                             per_auxiliary_markdown, route_figure, table_markdown, vecto_markdown)
from aux_truck.auxiliaries import AuxParamsError
from aux_truck.routes import bundled_routes, load_route, RouteError
from aux_truck.simulation import simulate_route
from aux_truck.vehicle import load_vehicle, VehicleError


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='audit', description='Fuel audit of the seven auxiliaries on a route (Table 1).')
    p.add_argument('--route', required=True, help=f'bundled route ({", ".join(bundled_routes())}) or a .vdri/.csv file')
    p.add_argument('--aux-set', default='both', choices=AUX_SET_CHOICES,
                   help='auxiliary parameter set (both = new and old)')
    p.add_argument('--json', metavar='FILE', help='write the results as JSON (a list, one object per route and set)')
    p.add_argument('--figure', metavar='FILE', help='write altitude, speed and drive power over distance as PNG')
    p.add_argument('--ambient-temp-degc', type=float, default=20.0, help='ambient air temperature [degC]')
    p.add_argument('--per-auxiliary', action='store_true', help='also print the per-auxiliary table')
    p.add_argument('--compare-paper', action='store_true',
                   help="also print the paper's Table 1 beside ours, with g/kWh and fuel cut-off shares")
    p.add_argument('--compare-vecto', action='store_true',
                   help="also print each auxiliary beside VECTO's declaration value (class 5, long haul)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        route = load_route(args.route)
        vehicle = load_vehicle()
        trace = simulate_route(route, vehicle, ambient_temp_degc=args.ambient_temp_degc)
        results = [audit_trace(trace, s, vehicle, route.name) for s in expand_aux_sets(args.aux_set)]
        comparison = [c for c in (paper_comparison(trace, r, vehicle) for r in results) if c is not None] \
            if args.compare_paper else []
        if args.json:
            with open(args.json, 'w', encoding='utf-8') as fh:
                json.dump(results, fh, indent=2)
        if args.figure:
            route_figure(trace, args.figure, title=route.name)
    except (RouteError, VehicleError, AuxParamsError, ValueError) as exc:
        print(f'audit: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:
        print(f'audit: {exc.filename}: {exc.strerror}', file=sys.stderr)
        return 2
    print(table_markdown(results))
    if args.per_auxiliary:
        print()
        print(per_auxiliary_markdown(results))
    if args.compare_paper:
        print()
        print(comparison_markdown(comparison) if comparison else
              f"(the paper's Table 1 has no row for route {route.name} and set {args.aux_set})")
    if args.compare_vecto:
        for r in results:
            print()
            print(vecto_markdown(r))
    return 0


if __name__ == '__main__':
    sys.exit(main())
