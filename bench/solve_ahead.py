"""
Solving ahead (`solve_ahead_s`, doc/controller.md section 7): the in-process loop and the graph at several leads.

    python bench/solve_ahead.py --route koblenz_trier --leads 0 10 30 60              # in-process, one line a lead
    python bench/solve_ahead.py --route koblenz_trier --graph --leads 0 30 --repeat 2   # the graph, alternating
    python bench/solve_ahead.py --compare results/solve_ahead/route   # run_route summaries, off against on

Each line: the lead, wall time, the solves (taken ahead, discarded), their total time, the energy, the load.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def in_process(route: str, lead_s: float) -> dict:
    from aux_bringup.closed_loop import read_road, run_closed_loop
    from aux_controller.settings import ControllerSettings, default_config_path
    from bench_graph import _bag
    settings = ControllerSettings.from_yaml(default_config_path()).replace(time_budget_s=30.0, solve_ahead_s=lead_s)
    road = read_road(_bag(route), settings.problem.step_s)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    run = run_closed_loop(road, 'optimal', settings, plant='truth', record=False)
    wall = time.perf_counter() - t0
    s = run['summary']
    return {'mode': 'in_process', 'route': route, 'solve_ahead_s': lead_s, 'wall_s': round(wall, 2),
            'solves': len(run['solve_times_s']), 'taken_ahead': run['solves_ahead'][0],
            'discarded_ahead': run['solves_ahead'][1], 'waited_at_due_s': round(run['solves_ahead'][2], 2),
            'solving_ahead_s': round(run['solves_ahead'][3], 2),
            'solve_total_s': round(float(sum(run['solve_times_s'])), 2),
            'energy_from_engine_kwh': s['energy_from_engine_kwh'], 'energy_headline_kwh': s.get('energy_headline_kwh'),
            'load': f'{load:.1f} -> {os.getloadavg()[0]:.1f}'}


def graph(route: str, lead_s: float, output: str, switch_interval_s: float | None = None) -> dict:
    import argparse as ap
    import pathlib
    import re
    import shutil
    from aux_bringup.graph import LOCKSTEP_WAIT_S, run_graph
    from bench_graph import _bag
    load = os.getloadavg()[0]
    shutil.rmtree(output, ignore_errors=True)
    args = ap.Namespace(bag=str(_bag(route)), controller='optimal', solver='nlp', predictor='oracle',
                        horizon_s=600.0, control_horizon_s=100.0, output=output, no_progress=True,
                        initial_coolant_temp_degc=85.0, initial_soc=0.55, time_budget_s=None,
                        lockstep_wait_s=LOCKSTEP_WAIT_S, param=[f'controller:solve_ahead_s:={lead_s}'], json=None)
    if switch_interval_s is not None:
        args.param.append(f'controller:solve_ahead_switch_interval_s:={switch_interval_s}')
    summary = run_graph(args)
    phases = summary.get('wall_phases_s', {})
    logs = '\n'.join(p.read_text(errors='replace') for p in pathlib.Path(output).rglob('controller.log'))
    ahead = re.search(r'solves started ahead: (\d+) taken, (\d+) discarded, ([0-9.]+) s waited[^,]*'
                      r'(?:, ([0-9.]+) s of)?', logs)
    return {'mode': 'graph', 'route': route, 'solve_ahead_s': lead_s, 'wall_s': round(summary['wall_s'], 2),
            **{f'{k}_s': round(v, 2) for k, v in phases.items()},
            'x_real_time': round(summary['duration_s'] / summary['wall_s'], 1),
            'taken_discarded_waited_s_solving_s': ahead.groups() if ahead else None,
            'late_solves': logs.count('solve late'),
            'energy_from_engine_kwh': summary['energy_from_engine_kwh'],
            'load': f'{load:.1f} -> {os.getloadavg()[0]:.1f}'}


def compare(directory: str) -> None:
    """A markdown table of the run_route summaries <bag>_<variant>_off.json against _on.json in directory."""
    import glob
    print('| bag | variant | headline off kWh | on kWh | on - off % | outside s off / on | rise max K | '
          'flow min kg/s | gen max / rated W | buffer min / max W (limits) | buffer at limit s off / on | '
          'fallback s off / on |')
    print('|---|---|---:|---:|---:|---|---:|---:|---|---|---|---|')
    for off_path in sorted(glob.glob(os.path.join(directory, '*_off.json'))):
        on_path = off_path[:-len('_off.json')] + '_on.json'
        if not os.path.exists(on_path):
            print(f'| {os.path.basename(off_path)} | (no run with it) |')
            continue
        off, on = (json.load(open(p)) for p in (off_path, on_path))
        e, c = on['electrical'], on['coolant_side']
        variant = e['variant']
        bag = os.path.basename(off_path)[:-len('_off.json')].replace('_' + variant, '')
        change = 100.0 * (on['energy_headline_kwh'] - off['energy_headline_kwh']) / off['energy_headline_kwh']
        print(f"| {bag} | {variant} | {off['energy_headline_kwh']:.4f} | {on['energy_headline_kwh']:.4f} | "
              f"{change:+.3f} | {off['constraint_violation_s']:g} / {on['constraint_violation_s']:g} | "
              f"{c['rise_k']['max']:.2f} | {c['flow_kg_per_s']['min']:.2f} | "
              f"{e['generator_power_w']['max']:.0f} / {e['generator_max_power_w']:.0f} | "
              f"{e['buffer_power_w']['min']:.0f} / {e['buffer_power_w']['max']:.0f} "
              f"({e['buffer_power_w']['discharge_limit']:.0f} / {e['buffer_power_w']['charge_limit']:.0f}) | "
              f"{off['electrical']['buffer_at_power_limit_s']:g} / {e['buffer_at_power_limit_s']:g} | "
              f"{off['fallback_s']:g} / {on['fallback_s']:g} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--route', default='koblenz_trier')
    ap.add_argument('--leads', type=float, nargs='+', default=[0.0, 30.0])
    ap.add_argument('--graph', action='store_true', help='the lockstep graph instead of the in-process loop')
    ap.add_argument('--repeat', type=int, default=1, help='the leads in turn this many times')
    ap.add_argument('--output', default='results/solve_ahead', help='graph: the results bags and logs go here')
    ap.add_argument('--switch-interval-s', type=float, default=None,
                    help="graph: the controller node's solve_ahead_switch_interval_s (default: the node's)")
    ap.add_argument('--compare', metavar='DIR', help='tabulate run_route summaries *_off.json against *_on.json')
    args = ap.parse_args(argv)
    if args.compare:
        compare(args.compare)
        return 0
    for i in range(args.repeat):
        for lead in args.leads:
            row = (graph(args.route, lead, f'{args.output}/graph_{args.route}_{lead:g}_{i}', args.switch_interval_s)
                   if args.graph
                   else in_process(args.route, lead))
            print(json.dumps(row), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
