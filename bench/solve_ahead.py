"""
Solving ahead (`solve_ahead_s`, doc/controller.md section 7): the in-process loop and the graph at several leads.

    python bench/solve_ahead.py --route koblenz_trier --leads 0 10 30 60              # in-process, one line a lead
    python bench/solve_ahead.py --route koblenz_trier --graph --leads 0 30 --repeat 2   # the graph, alternating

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
            'solve_total_s': round(float(sum(run['solve_times_s'])), 2),
            'energy_from_engine_kwh': s['energy_from_engine_kwh'], 'energy_headline_kwh': s.get('energy_headline_kwh'),
            'load': f'{load:.1f} -> {os.getloadavg()[0]:.1f}'}


def graph(route: str, lead_s: float, output: str) -> dict:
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
    summary = run_graph(args)
    phases = summary.get('wall_phases_s', {})
    logs = '\n'.join(p.read_text(errors='replace') for p in pathlib.Path(output).rglob('controller.log'))
    ahead = re.search(r'solves started ahead: (\d+) taken, (\d+) discarded, ([0-9.]+) s waited', logs)
    return {'mode': 'graph', 'route': route, 'solve_ahead_s': lead_s, 'wall_s': round(summary['wall_s'], 2),
            **{f'{k}_s': round(v, 2) for k, v in phases.items()},
            'x_real_time': round(summary['duration_s'] / summary['wall_s'], 1),
            'taken_discarded_waited_s': ahead.groups() if ahead else None,
            'late_solves': logs.count('solve late'),
            'energy_from_engine_kwh': summary['energy_from_engine_kwh'],
            'load': f'{load:.1f} -> {os.getloadavg()[0]:.1f}'}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--route', default='koblenz_trier')
    ap.add_argument('--leads', type=float, nargs='+', default=[0.0, 30.0])
    ap.add_argument('--graph', action='store_true', help='the lockstep graph instead of the in-process loop')
    ap.add_argument('--repeat', type=int, default=1, help='the leads in turn this many times')
    ap.add_argument('--output', default='results/solve_ahead', help='graph: the results bags and logs go here')
    args = ap.parse_args(argv)
    for i in range(args.repeat):
        for lead in args.leads:
            row = (graph(args.route, lead, f'{args.output}/graph_{args.route}_{lead:g}_{i}') if args.graph
                   else in_process(args.route, lead))
            print(json.dumps(row), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
