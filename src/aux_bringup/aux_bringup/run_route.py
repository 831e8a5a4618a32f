"""``run_route``: the closed loop over one road bag in one process (plant, controller, prediction)."""
from __future__ import annotations

import argparse
import json
import pathlib
import sys


def build_parser() -> argparse.ArgumentParser:
    from aux_common.cli import deprecated_alias, parser
    ap = parser('aux_bringup', 'run_route', __doc__)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument('--bag', help='road bag directory (vehicle/state, vehicle/external_variables)')
    src.add_argument('--route', help="instead of a bag: a bundled route name or route file, driven by the truck's "
                                     'simulation')
    ap.add_argument('--plant', choices=['truth', 'model'], default='truth',
                    help='truth: aux_plant.plant.Plant with the fitted control model (default); '
                         'model: the control model (1) itself as a stand-in plant')
    ap.add_argument('--ambient-temp-degc', type=float, default=20.0, help='ambient temperature for --route [degC]')
    # the name before --ambient-temp-degc (audit and make_road_bag use that one): kept for one release
    deprecated_alias(ap, '--ambient-degc', '--ambient-temp-degc', type=float)
    ap.add_argument('--controller', required=True, choices=['optimal', 'rule_based', 'traditional', 'clairvoyant'],
                    help='controller kind (aux_controller.factory; clairvoyant: the whole route planned in advance)')
    ap.add_argument('--solver', choices=['pmp', 'nlp'], default=None,
                    help='optimal controller solver (default from config)')
    ap.add_argument('--predictor', choices=['oracle', 'map'], default='oracle',
                    help='oracle: the recorded future; map: GPS fixes matched on the route map')
    ap.add_argument('--estimate-mass', action=argparse.BooleanOptionalAction, default=None,
                    help='with --predictor map: forecast at the online mass estimate once trusted (default on, as '
                         "the predictor node's estimate_mass); --no-estimate-mass: at the assumed vehicle's mass")
    ap.add_argument('--grid', choices=['graded', 'uniform'], default=None,
                    help="the optimal controller's NLP grid (default from config: graded; uniform: step_s throughout, "
                         'the 1 s grid; solver pmp is always uniform)')
    ap.add_argument('--horizon-s', type=float, default=None, help='prediction horizon tp [s] (default 600)')
    ap.add_argument('--control-horizon-s', type=float, default=None, help='control horizon tc [s] (default 100)')
    ap.add_argument('--time-budget-s', type=float, default=None,
                    help='wall-time budget per solve [s]; later solves switch to the fallback (default from config)')
    ap.add_argument('--electrical', default=None, metavar='NAME',
                    help='electrical variant for plant and controller: 24v_lundell_lfp, 48v_bsg_li_ion, legacy_18kw '
                         'or a variant file (default: the controller config; doc/controller.md)')
    ap.add_argument('--config', default=None, help='controller YAML (default: aux_controller config/controller.yaml)')
    ap.add_argument('--output', default=None, help='write the results bag into this directory')
    ap.add_argument('--no-progress', action='store_true', help='no progress on stderr')
    ap.add_argument('--no-wall-times', action='store_true',
                    help='write solve times as NaN in the --output bag, so repeated runs give bit-identical bags')
    ap.add_argument('--json', default=None, help='write the summary JSON to this file (default: stdout)')
    ap.add_argument('--figure', default=None, help='PNG of the run in the layout of the paper Figs. 14-15 '
                                                   '(default: <output>.png when --output is given)')
    ap.add_argument('--no-figure', action='store_true', help='no PNG, also with --output (saves the traditional '
                                                             'reference run the figure needs)')
    ap.add_argument('--clairvoyant-step-s', type=float, default=None,
                    help="grid step of the clairvoyant [s] (default: the controller's step; coarser is no bound)")
    ap.add_argument('--clairvoyant-replan-s', type=float, default=600.0,
                    help='the clairvoyant re-solves the remaining route this often against the truth plant [s]')
    ap.add_argument('--horizon-study', action='store_true',
                    help='instead of one run: optimal for tp in 60,120,300,600,900 s, table (JSON) and figure')
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from aux_common.bagio import BagError
    try:
        return _run(args)
    except (ValueError, NotImplementedError, OSError, BagError) as exc:
        print(f'run_route: error: {exc}', file=sys.stderr)
        return 2


class _RunProgress:
    """The simulated steps on stderr (aux_bringup.progress.Progress): ten lines in a log."""

    def __init__(self, prefix: str):
        import time
        from aux_bringup.progress import Progress
        self._clock = time.monotonic
        self._t0 = self._clock()
        self._bar = Progress(sys.stderr, prefix=prefix, quarters=10)

    def __call__(self, done: int, total: int, t_s: float) -> None:
        self._bar.update(done, total, t_s, self._clock() - self._t0)

    def close(self) -> None:
        self._bar.close()


def _settings(args):
    from aux_controller.factory import load_settings
    changes = {}
    if args.solver:
        changes['solver'] = args.solver
    if args.time_budget_s is not None:
        changes['time_budget_s'] = args.time_budget_s
    if args.grid:
        changes['grid'] = args.grid
    if args.horizon_s is not None:
        changes['horizon_s'] = args.horizon_s
    settings = load_settings(args.config)
    if args.control_horizon_s is not None:
        changes['control_horizon_s'] = args.control_horizon_s
    elif args.horizon_s is not None and args.horizon_s < settings.supervision.control_horizon_s:
        changes['control_horizon_s'] = args.horizon_s
    return settings.replace(**changes) if changes else settings


def _run(args) -> int:
    from aux_bringup.closed_loop import dump_json, read_road, road_from_route, run_closed_loop, write_run_bag
    if args.estimate_mass is not None and (args.predictor != 'map' or args.controller != 'optimal'
                                           or args.horizon_study):
        raise ValueError(f"--{'' if args.estimate_mass else 'no-'}estimate-mass: only with --controller optimal "
                         f'--predictor map (the map forecast is what the estimate changes)')
    settings = _settings(args)
    map_route = None
    if args.bag:
        road = read_road(args.bag, settings.problem.step_s)
        if args.predictor == 'map':
            from aux_common.road_bag import read_road_bag
            map_route = read_road_bag(args.bag, require_route=True).route
    else:
        road = road_from_route(args.route, args.ambient_temp_degc)
        if args.predictor == 'map':
            from aux_truck.routes import load_route
            map_route = load_route(args.route)
    if args.horizon_study:
        from aux_bringup.studies import horizon_study, plot_horizon_study
        rows = horizon_study(road, settings, plant=args.plant)
        text = json.dumps(rows, indent=2)
        if args.json:
            pathlib.Path(args.json).write_text(text)
        else:
            print(text)
        if args.figure:
            plot_horizon_study(rows, args.figure)
        return 0
    progress = None if args.no_progress else _RunProgress(f'[run_route] {args.controller}')
    run = run_closed_loop(road, args.controller, settings, predictor=args.predictor, plant=args.plant,
                          clairvoyant_step_s=args.clairvoyant_step_s,
                          clairvoyant_replan_s=args.clairvoyant_replan_s, map_route=map_route,
                          electrical=args.electrical, progress=progress,
                          estimate_mass=args.estimate_mass is not False)
    if progress is not None:
        progress.close()
    from aux_bringup.results import run_provenance
    if args.bag:
        run['summary']['inputs'].update(bag=str(args.bag), **run_provenance(road_bag=args.bag))
    else:
        from aux_truck.routes import load_route
        run['summary']['inputs'].update(run_provenance(route=load_route(args.route)))
    from aux_bringup.results import limits_note, results_from_run, store_run_inputs
    run['summary']['limits_note'] = limits_note(results_from_run(run), run['summary'], args.controller)
    if args.controller == 'optimal':
        from aux_bringup.results import late_fallback_note
        reasons = [st.get('fallback_reason', '') if st.get('fallback_active') else '' for st in run['statuses']]
        note = late_fallback_note(run['summary'], reasons, settings.problem.step_s, settings.supervision.time_budget_s)
        run['summary']['late_fallback_note'] = note   # extra: '' unless late solves drove much of the route
        if note:
            print(f'run_route: note: {note}', file=sys.stderr)
    if args.json:
        dump_json(run['summary'], args.json)
    else:
        print(json.dumps(run['summary'], indent=2, default=float))
    if args.output:
        write_run_bag(args.output, run, wall_times=not args.no_wall_times)
        store_run_inputs(args.output, run['summary']['inputs'])
    figure = None if args.no_figure else (
        args.figure or (str(pathlib.Path(args.output).with_suffix('.png')) if args.output else None))
    if figure:
        from aux_bringup.report import plot_comparison
        ref = None
        if args.controller != 'traditional':
            ref = results_from_run(run_closed_loop(road, 'traditional', settings, plant=args.plant,
                                                   electrical=args.electrical))
        p = settings.problem
        plot_comparison(results_from_run(run), ref, f'{road.trace.route_name}: {args.controller}'
                        + (' against traditional' if ref is not None else ''), figure,
                        (p.coolant_min_degc, p.coolant_max_degc), (p.soc_min, p.soc_max))
    return 0


if __name__ == '__main__':
    sys.exit(main())
