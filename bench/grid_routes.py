"""
The graded grid against the 1 s grid in the closed loop, on bundled road bags (doc/controller.md 17).

One in-process optimal run (truth plant, oracle prediction, the default settings otherwise) per bag
and grid; the time budget is raised so that a slow solve on a loaded machine does not switch to the
fallback and make the two grids' runs differ for another reason than the grid. Prints one JSON line
per run and writes them all to --json. Not part of ``make bench`` (minutes per run).

    nice -n 10 python bench/grid_routes.py --bags bags/koblenz_trier --grids uniform graded --json out.json
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import time

import numpy as np

from aux_bringup.closed_loop import read_road, run_closed_loop
from aux_controller.settings import ControllerSettings, default_config_path, SettingsError


def run_one(bag: str, grid: str, budget_s: float, changes: dict | None = None) -> dict:
    settings = ControllerSettings.from_yaml(default_config_path()).replace(grid=grid, time_budget_s=budget_s,
                                                                           **(changes or {}))
    road = read_road(bag, settings.problem.step_s)
    load0 = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    out = run_closed_loop(road, 'optimal', settings, plant='truth')
    wall_s, cpu_s = time.perf_counter() - t0, time.process_time() - c0
    s = out['summary']
    solved = [st for st in out['statuses'] if st['solved']]
    times = np.array([st['solve_time_s'] for st in solved]) * 1e3
    iters = np.array([st['iterations'] for st in solved])
    return {'bag': pathlib.Path(bag).name, 'grid': grid, 'changes': changes or {},
            'stages': len(settings.problem.stage_steps),
            'energy_kwh': s['energy_from_engine_kwh'],
            'energy_soc_corrected_kwh': s['energy_from_engine_soc_corrected_kwh'],
            'outside_s': s['constraint_violation_s'],
            'outside_by_side_s': {k: v for k, v in s['time_outside_s'].items() if v > 0},
            'coolant_max_degc': float(np.max(out['series']['coolant_temp_degc'])),
            'soc_range': [float(np.min(out['series']['soc'])), float(np.max(out['series']['soc']))],
            'fallback_s': float(np.sum(out['series']['fallback'])),
            'solves': len(solved), 'solve_median_ms': float(np.median(times)),
            'solve_p99_ms': float(np.percentile(times, 99)), 'iterations_median': float(np.median(iters)),
            'iterations_p99': float(np.percentile(iters, 99)), 'run_wall_s': wall_s, 'run_cpu_s': cpu_s,
            'load_start': load0, 'load_end': os.getloadavg()[0]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--bags', nargs='+', required=True, help='road bag directories')
    parser.add_argument('--grids', nargs='+', default=['uniform', 'graded'], choices=['uniform', 'graded'])
    parser.add_argument('--time-budget-s', type=float, default=60.0, help='per solve (default 60 s)')
    parser.add_argument('--set', nargs='*', default=[], metavar='NAME=VALUE',
                        help='other controller settings by flat name (numbers as floats), e.g. grid_max_step_s=10')
    parser.add_argument('--json', help='write the runs as a JSON list to this file')
    args = parser.parse_args(argv)
    changes = {}
    for item in args.set:
        name, _, value = item.partition('=')
        try:
            changes[name] = float(value)
        except ValueError:
            changes[name] = value
    rows = []
    for bag in args.bags:
        for grid in args.grids:
            try:
                row = run_one(bag, grid, args.time_budget_s, changes)
            except (SettingsError, OSError, ValueError) as exc:
                print(f'grid_routes: {bag} ({grid}): {exc}'.splitlines()[0], file=sys.stderr)
                return 2
            print(json.dumps(row), flush=True)
            rows.append(row)
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(rows, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
