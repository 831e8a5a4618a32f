"""``evaluate_predictor``: map-matching and forecast error tables on the bundled routes."""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys

from aux_common.bagio import BagError
from aux_predictor.evaluation import DEFAULT_ROUTES, evaluate_route, format_tables, GpsScenario, load_route_and_trace
from aux_predictor.forecast import MapForecaster
from aux_predictor.traffic import TrafficConfig


def _positive(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f'must be a finite number > 0, got {text}')
    return value


def _share(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f'must be within [0, 1], got {text}')
    return value


def main(argv=None) -> int:
    """
    Print the evaluation tables (doc/predictor.md) of the routes asked for.

        ros2 run aux_predictor evaluate_predictor [--routes koblenz_trier sodertalje_norrkoping]
            [--seed 0] [--every-s 60] [--noise-m 5] [--outlier-share 0.01] [--dropout-s 30]
            [--truth-mass-kg M] [--estimate-mass] [--bags DIR] [--traffic-tau-s 180 | --no-traffic]

    With --bags, each route is read from the road bag DIR/<route>/ (its route profile, its vehicle
    states as the truth and its noise-free GPS fixes, degraded as asked); else the route is loaded and
    simulated with the road bags' vehicle model. The truth is the road bags' vehicle simulation of each
    route; with --truth-mass-kg it is simulated with that gross mass while the predictor keeps assuming
    the default 40 t truck (unknown payload). --no-traffic turns the map forecast's traffic factor off
    (the forecast as before it), --traffic-tau-s sets its decay time constant. --estimate-mass feeds
    the truth's vehicle states to the online mass estimate and forecasts with its mass once trusted
    (the predictor's estimate_mass), and prints the estimate's trajectory (doc/predictor.md, section 9).
    """
    from aux_common.cli import parser as cli_parser
    parser = cli_parser('aux_predictor', 'evaluate_predictor', __doc__)
    parser.add_argument('--routes', nargs='+', default=list(DEFAULT_ROUTES), help='bundled route names or route files')
    parser.add_argument('--seed', type=int, default=0, help='seed of the GPS degradation')
    parser.add_argument('--every-s', type=_positive, default=60.0, help='[s] spacing of the forecast starts')
    parser.add_argument('--noise-m', type=_positive, default=5.0, help='[m] per-axis GPS noise std')
    parser.add_argument('--outlier-share', type=_share, default=0.01, help='[-] share of outlier fixes')
    parser.add_argument('--dropout-s', type=_positive, default=30.0, help='[s] length of the GPS dropout')
    parser.add_argument('--truth-mass-kg', type=_positive, default=None,
                        help="[kg] gross mass of the simulated truth (default: the predictor's own vehicle)")
    parser.add_argument('--estimate-mass', action='store_true',
                        help='forecast with the online mass estimate once trusted (default: the assumed mass)')
    parser.add_argument('--bags', default=None, help='directory holding the road bags <route>/ (default: simulate)')
    parser.add_argument('--traffic-tau-s', type=_positive, default=TrafficConfig().decay_tau_s,
                        help="[s] decay time constant of the map forecast's traffic factor")
    parser.add_argument('--no-traffic', action='store_true', help='the map forecast without the traffic factor')
    args = parser.parse_args(argv)
    traffic = None if args.no_traffic else dataclasses.replace(TrafficConfig(), decay_tau_s=args.traffic_tau_s)
    if args.bags is not None and args.truth_mass_kg is not None:
        parser.error('--truth-mass-kg needs the simulated truth, not --bags')
    scenario = dataclasses.replace(GpsScenario(), noise_sigma_m=args.noise_m, outlier_share=args.outlier_share,
                                   dropout_duration_s=args.dropout_s)
    results = {}
    mass_lines = []
    for name in args.routes:
        try:
            base_fixes = None
            if args.bags is not None:
                from aux_common.road_bag import read_road_bag
                bag = read_road_bag(f'{args.bags}/{name}', require_route=True)
                route, trace = bag.route, bag.trace
                base_fixes = (bag.fix_time_s, bag.fix_latitude_deg, bag.fix_longitude_deg)
            else:
                route, trace = load_route_and_trace(name, args.truth_mass_kg)
            # a bag is named by its directory: drives of one route (aux_truck make_drive) share its map's name
            key = name if args.bags is not None else route.name
            estimator = _mass_estimator() if args.estimate_mass else None
            results[key] = evaluate_route(route, trace, seed=args.seed, scenario=scenario, every_s=args.every_s,
                                          base_fixes=base_fixes, forecaster=MapForecaster(route, traffic=traffic),
                                          mass_estimator=estimator)
            if estimator is not None:
                # a bag's mass is not known here; the simulated truth's is --truth-mass-kg or the vehicle's
                mass_lines.append(_mass_line(key, trace, args.truth_mass_kg, simulated=args.bags is None))
        except (ValueError, OSError, BagError) as exc:
            print(f'evaluate_predictor: route {name!r}: {exc}', file=sys.stderr)
            return 2
    print(format_tables(results))
    if mass_lines:
        print('\nOnline mass estimate over the whole drive (doc/predictor.md, section 9):\n')
        print('\n'.join(mass_lines))
    return 0


def _mass_estimator():
    from aux_predictor.mass_estimation import MassEstimator
    from aux_truck.vehicle import load_vehicle
    return MassEstimator(load_vehicle())


def _mass_line(name, trace, truth_mass_kg, simulated=True) -> str:
    from aux_predictor.evaluation import mass_trajectory, settled_distance_m
    from aux_truck.vehicle import load_vehicle
    truth = truth_mass_kg or (load_vehicle().mass_kg if simulated else None)
    traj = mass_trajectory(trace, _mass_estimator())
    trusted = traj['trusted'] > 0.5
    first_trusted = f"{traj['distance_m'][trusted][0] / 1e3:.1f} km" if trusted.any() else 'never'
    if truth is None:
        return (f"{name}: final {traj['mass_kg'][-1]:.0f} kg (std {traj['std_kg'][-1]:.0f} kg, "
                f"{traj['n_samples'][-1]:.0f} windows of {traj['n_states'][-1]:.0f} of {len(trace)} states used), "
                f'trusted from {first_trusted} (the true mass is not known here)')
    settled_km = settled_distance_m(traj, truth, 0.02) / 1e3
    return (f"{name}: truth {truth:.0f} kg, final {traj['mass_kg'][-1]:.0f} kg (std {traj['std_kg'][-1]:.0f} kg, "
            f"{traj['n_samples'][-1]:.0f} windows of {traj['n_states'][-1]:.0f} of {len(trace)} states used), "
            f'trusted from {first_trusted}, within 2 % from {settled_km:.2f} km')


if __name__ == '__main__':
    sys.exit(main())
