"""
Benchmark of the fleet-study engine (wired into ``make bench`` by bench/run.py).

On the bundled example spec (``src/aux_bringup/config/study_example.yaml``; another with
``AUX_BENCH_STUDY_SPEC=FILE``): study throughput with 1 and 2 local workers (cold road cache each
time), the scaling ratio (target at least 1.7 on 2 cores), and the engine's overhead against the same
closed loops run one after the other in one process without it (roads simulated in memory, no bags,
no Dask; target under 5 %). The machine's load average is part of the figures: on a shared machine
the other users' load lowers the scaling.
"""
from __future__ import annotations

import os
import pathlib
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / 'src' / 'aux_bringup' / 'config' / 'study_example.yaml'


def _in_process(spec) -> float:
    """The study's closed loops by hand in this process: each road simulated once, each run on it."""
    from aux_bringup.closed_loop import RoadData, run_closed_loop
    from aux_bringup.study import _vehicle
    from aux_bringup.study_spec import expand_tasks
    from aux_controller.factory import load_settings
    from aux_truck.routes import load_route
    from aux_truck.simulation import simulate_route
    t0 = time.perf_counter()
    roads = {}
    for task in expand_tasks(spec):
        key = (task['route_source'], task['ambient_degc'], task['gross_mass_kg'])
        if key not in roads:
            trace = simulate_route(load_route(task['route_source']), _vehicle(task),
                                   ambient_temp_degc=task['ambient_degc'], driver=task['driver'])
            roads[key] = RoadData.from_trace(trace)
        changes = dict(task['settings'])
        if task['horizon_s'] is not None:
            changes.update(horizon_s=task['horizon_s'], control_horizon_s=task['control_horizon_s'])
        run_closed_loop(roads[key], task['controller'], load_settings(**changes),
                        predictor=task['predictor'] or 'oracle', plant=task['plant'], record=False)
    return time.perf_counter() - t0


def bench_study() -> dict:
    from aux_bringup.study import run_study
    from aux_bringup.study_spec import expand_tasks, load_spec
    spec = load_spec(os.environ.get('AUX_BENCH_STUDY_SPEC', EXAMPLE))
    n = len(expand_tasks(spec))
    out = {'spec': pathlib.Path(spec.path).name, 'tasks': n, 'load_average_1min_start': os.getloadavg()[0]}
    walls = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory(prefix='bench_study_') as tmp:
            run = run_study(spec, tmp, workers=workers, progress=False, log=lambda *_: None)
            assert run.failed == 0 and run.ran == n
            walls[workers] = run.wall_s
        out[f'wall_{workers}_workers_s'] = run.wall_s
        out[f'throughput_{workers}_workers_tasks_per_min'] = n / run.wall_s * 60.0
    out['scaling_ratio'] = walls[1] / walls[2]
    out['scaling_ratio_target'] = 1.7
    out['scaling_ratio_met'] = out['scaling_ratio'] >= 1.7
    baseline = _in_process(spec)
    out['in_process_wall_s'] = baseline
    out['engine_overhead_percent'] = 100.0 * (walls[1] / baseline - 1.0)
    out['engine_overhead_percent_target'] = 5.0
    out['engine_overhead_percent_met'] = out['engine_overhead_percent'] < 5.0
    out['load_average_1min_end'] = os.getloadavg()[0]
    return out


if __name__ == '__main__':
    for key, value in bench_study().items():
        print(f'{key}: {value}')
