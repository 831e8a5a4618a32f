"""
Benchmark of the fleet-study engine (wired into ``make bench`` by bench/run.py).

On the bundled example spec (``src/aux_bringup/config/study_example.yaml``; another with
``AUX_BENCH_STUDY_SPEC=FILE``): study throughput with 1 and 2 local workers (cold road cache each
time), the scaling ratio (target at least 1.7 on 2 cores), and the engine's overhead against the same
closed loops run one after the other in one fresh process without it (roads simulated in memory, no
bags, no Dask, the solver built once as in a worker; target under 5 %). The three are interleaved
and repeated (``AUX_BENCH_STUDY_REPEATS``, default 3; the order of 1 and 2 workers alternates), so
that a shared machine's changing load falls on all alike: median and spread (min-max) of each. The
1-worker runs' time is also split from the table: closed loops, road builds, and the rest (the
cluster's start, the workers' imports, submission, result files). The machine's load average is
printed with the figures. The 1-worker study is also paired with the same tasks in one process task by
task (``paired``): the same energies, the runs' CPU ratio (process and task thread) and the engine's own
cost. ``AUX_BENCH_STUDY_SCALING=0`` runs that comparison only (no 2-worker study, no bare loops).
"""
from __future__ import annotations

import json
import os
import pathlib
import resource
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / 'src' / 'aux_bringup' / 'config' / 'study_example.yaml'

# The same closed loops by hand, in a fresh interpreter: each road simulated once (in memory), each run on it.
IN_PROCESS = """
import sys, time
t0 = time.perf_counter()
from aux_bringup.closed_loop import RoadData, run_closed_loop
from aux_bringup.study_grid import expand_tasks
from aux_bringup.study_spec import load_spec
from aux_bringup.study_task import _vehicle
from aux_controller.factory import fitted_model, load_settings
from aux_truck.routes import load_route
from aux_truck.simulation import simulate_route
roads = {}
for task in expand_tasks(load_spec(sys.argv[1])):
    key = (task['route_source'], task['ambient_degc'], task['gross_mass_kg'])
    if key not in roads:
        trace = simulate_route(load_route(task['route_source']), _vehicle(task),
                               ambient_temp_degc=task['ambient_degc'], driver=task['driver'])
        roads[key] = RoadData.from_trace(trace)
    changes = dict(task['settings'])
    if task['horizon_s'] is not None:
        changes.update(horizon_s=task['horizon_s'], control_horizon_s=task['control_horizon_s'])
    run_closed_loop(roads[key], task['controller'], load_settings(**changes), params=fitted_model(),
                    predictor=task['predictor'] or 'oracle', plant=task['plant'], record=False, reuse_solver=True)
print(time.perf_counter() - t0)
"""


# The same tasks by the study's own functions, without Dask: the roads as the study builds them (once each,
# audited, written as a road bag in a temporary cache), the runs as a worker runs them.
IN_PROCESS_TASKS = """
import json, sys, tempfile, time
t0 = time.perf_counter()
tasks = {}   # key -> [wall_s, cpu_s, energy_from_engine_kwh, thread_cpu_s] of each run, as the study's table has them
from aux_bringup.study_grid import expand_tasks
from aux_bringup.study_spec import load_spec
from aux_bringup.study_task import build_road_task, code_version, road_key, run_task
version = code_version()
with tempfile.TemporaryDirectory(prefix='bench_study_tasks_') as cache:
    roads = {}
    for task in expand_tasks(load_spec(sys.argv[1])):
        rk = road_key(task, version['hash'])
        if rk not in roads:
            roads[rk] = build_road_task(task, version['hash'], cache)
        rec = run_task(task, version['hash'], cache, version['version'], roads[rk])
        if rec['status'] != 'ok':
            raise SystemExit(f"task failed: {rec['error']}")
        tasks[rec['key']] = [rec['wall_s'], rec['cpu_s'], rec['summary']['energy_from_engine_kwh'], rec['thread_cpu_s']]
print(json.dumps({'wall_s': time.perf_counter() - t0, 'tasks': tasks}))
"""


def _cpu_s(who) -> float:
    """User + system CPU [s] of this process (RUSAGE_SELF) or of its ended descendants (RUSAGE_CHILDREN)."""
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


def _in_process(spec_path, script=IN_PROCESS) -> tuple[float, float, dict]:
    """
    Wall and CPU time [s] of ``script`` on the study in one fresh process, and its per-task records.

    Imports are included (a worker's too). The records: IN_PROCESS_TASKS's key -> [wall_s, cpu_s,
    energy_from_engine_kwh, thread_cpu_s]; empty for another script.
    """
    t0, c0 = time.perf_counter(), _cpu_s(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, '-c', script, str(spec_path)], capture_output=True, text=True,
                         check=False)
    if out.returncode != 0:
        raise RuntimeError(f'the in-process runs failed: {out.stderr.strip().splitlines()[-1:]}')
    last = out.stdout.strip().splitlines()[-1]
    tasks = json.loads(last)['tasks'] if last.startswith('{') else {}
    return time.perf_counter() - t0, _cpu_s(resource.RUSAGE_CHILDREN) - c0, tasks


def paired(study_tasks: dict, alone_tasks: dict) -> dict:
    """
    The study's runs against the same tasks' runs in one process, task by task (the keys both have).

    ``*_tasks``: key -> (wall_s, cpu_s, energy_from_engine_kwh, thread_cpu_s). Returns the tasks compared, how
    many gave the same energy to 1e-9 kWh (the same work: the closed loops are deterministic), and the summed
    and the median per-task ratios of CPU (the process's; the task thread's) and wall time (study over one
    process).
    """
    keys = sorted(set(study_tasks) & set(alone_tasks))
    if not keys:
        return {'tasks': 0}
    a = [study_tasks[k] for k in keys]
    b = [alone_tasks[k] for k in keys]
    same = sum(abs(x[2] - y[2]) <= 1e-9 for x, y in zip(a, b))
    return {'tasks': len(keys), 'same_energy': int(same),
            'cpu_ratio_sum': sum(x[1] for x in a) / sum(y[1] for y in b),
            'cpu_ratio_median': statistics.median(x[1] / y[1] for x, y in zip(a, b)),
            'thread_cpu_ratio_sum': sum(x[3] for x in a) / sum(y[3] for y in b),
            'wall_ratio_sum': sum(x[0] for x in a) / sum(y[0] for y in b)}


def _study(spec, workers: int) -> dict:
    """One study on a fresh local cluster with a cold road cache: its wall time and the table's time split."""
    import pandas as pd
    from aux_bringup.study import run_study
    c0 = _cpu_s(resource.RUSAGE_SELF) + _cpu_s(resource.RUSAGE_CHILDREN)
    with tempfile.TemporaryDirectory(prefix='bench_study_') as tmp:
        run = run_study(spec, tmp, workers=workers, progress=False, log=lambda *_: None)
        table = pd.read_parquet(run.table_parquet)
        tasks = {r.task_key: (r.wall_s, r.cpu_s, r.energy_from_engine_kwh, r.thread_cpu_s) for r in table.itertuples()}
        roads = {}
        for p in (pathlib.Path(tmp) / 'roads').glob('road-*/road.json'):
            roads[p.parent.name] = json.loads(p.read_text()).get('road_build_s', 0.0)
    # the client's and, once the cluster has closed, its workers' and nannies' CPU (descendants reaped)
    cpu_s = _cpu_s(resource.RUSAGE_SELF) + _cpu_s(resource.RUSAGE_CHILDREN) - c0
    if run.failed or run.ran != len(table):
        raise RuntimeError(f'{run.failed} of {run.total} tasks failed: {table["error"].dropna().unique()[:3]}')
    return {'wall_s': run.wall_s, 'cpu_s': cpu_s, 'runs_s': float(table['wall_s'].sum()),
            'roads_s': float(sum(roads.values())),
            'roads': len(roads), 'workers_used': int(table['worker'].nunique()), 'tasks': tasks}


def _progress(line: str) -> None:
    """Each run's figures as it ends (stderr), so that a bench cut short on a loaded machine still tells."""
    print(f'[bench_study] {line}', file=sys.stderr, flush=True)


def _spread(values) -> dict:
    return {'median': statistics.median(values), 'min': min(values), 'max': max(values)}


def bench_study() -> dict:
    from aux_bringup.study_grid import expand_tasks
    from aux_bringup.study_spec import load_spec
    spec_path = pathlib.Path(os.environ.get('AUX_BENCH_STUDY_SPEC', EXAMPLE))
    repeats = int(os.environ.get('AUX_BENCH_STUDY_REPEATS', '3'))
    # AUX_BENCH_STUDY_SCALING=0: the overhead only (1-worker studies against the same tasks in one process)
    scaling = os.environ.get('AUX_BENCH_STUDY_SCALING', '1') != '0'
    spec = load_spec(spec_path)
    n = len(expand_tasks(spec))
    out = {'spec': spec_path.name, 'tasks': n, 'repeats': repeats, 'load_average_1min_start': os.getloadavg()[0]}
    one, two, alone, alone_cpu, same, same_cpu, loads, pairs = [], [], [], [], [], [], [], []
    for rep in range(repeats):
        for workers in ((1, 2) if rep % 2 == 0 else (2, 1)) if scaling else (1,):
            (one if workers == 1 else two).append(_study(spec, workers))
            loads.append(os.getloadavg()[0])
            last = {k: v for k, v in (one if workers == 1 else two)[-1].items() if k != 'tasks'}
            _progress(f'repeat {rep + 1}, {workers} workers: {last}, load {loads[-1]:.1f}')
        if scaling:
            wall, cpu, _ = _in_process(spec_path)
            alone.append(wall)
            alone_cpu.append(cpu)
            loads.append(os.getloadavg()[0])
            _progress(f'repeat {rep + 1}, bare loops in one process: {wall:.1f} s wall, {cpu:.1f} s CPU, '
                      f'load {loads[-1]:.1f}')
        wall, cpu, tasks = _in_process(spec_path, IN_PROCESS_TASKS)
        pairs.append(paired(one[-1]['tasks'], tasks))
        same.append(wall)
        same_cpu.append(cpu)
        loads.append(os.getloadavg()[0])
        _progress(f'repeat {rep + 1}, the same tasks in one process: {wall:.1f} s wall, {cpu:.1f} s CPU, '
                  f'load {loads[-1]:.1f}; task by task against the 1-worker study: {pairs[-1]}')
    w1, w2 = [r['wall_s'] for r in one], [r['wall_s'] for r in two]
    for name, walls in (('1_workers', w1), ('2_workers', w2)):
        if walls:
            out[f'wall_{name}_s'] = _spread(walls)
            out[f'throughput_{name}_tasks_per_min'] = _spread([n / w * 60.0 for w in walls])
    if scaling:
        out['scaling_ratio'] = _spread([a / b for a, b in zip(w1, w2)])
        out['scaling_ratio_target'] = 1.7
        out['scaling_ratio_met'] = out['scaling_ratio']['median'] >= 1.7
    out['in_process_tasks_wall_s'] = _spread(same)
    out['engine_overhead_percent'] = _spread([100.0 * (a / b - 1.0) for a, b in zip(w1, same)])
    out['engine_overhead_percent_target'] = 5.0
    out['engine_overhead_percent_met'] = out['engine_overhead_percent']['median'] < 5.0
    # the same in CPU time, which another user's load inflates far less than wall time: what the engine
    # costs on top of the closed loops (cluster start, workers' imports, road bags, scheduling, result files)
    c1 = [r['cpu_s'] for r in one]
    out['cpu_1_worker_s'] = _spread(c1)
    if scaling:
        out['cpu_2_workers_s'] = _spread([r['cpu_s'] for r in two])
    out['in_process_tasks_cpu_s'] = _spread(same_cpu)
    out['engine_cpu_overhead_percent'] = _spread([100.0 * (a / b - 1.0) for a, b in zip(c1, same_cpu)])
    # the study against the bare closed loops: the engine, the road bags and the audit together
    if scaling:
        out['bare_loops_wall_s'] = _spread(alone)
        out['bare_loops_cpu_s'] = _spread(alone_cpu)
        out['study_over_bare_loops_percent'] = _spread([100.0 * (a / b - 1.0) for a, b in zip(w1, alone)])
        out['study_over_bare_loops_cpu_percent'] = _spread([100.0 * (a / b - 1.0) for a, b in zip(c1, alone_cpu)])
    # Task by task (the 1-worker study of a repeat against the one-process run of the same repeat): if every
    # task gave the same energy, both did the same work, and the CPU ratio of the runs is what running inside
    # a worker costs a closed loop. The engine's own cost is the rest of the study's wall time beside them.
    same_energy, compared = sum(p.get('same_energy', 0) for p in pairs), sum(p['tasks'] for p in pairs)
    out['paired_tasks_same_energy'] = f'{same_energy} of {compared}'
    if all(p['tasks'] for p in pairs):
        out['paired_run_cpu_ratio'] = _spread([p['cpu_ratio_sum'] for p in pairs])
        out['paired_run_cpu_ratio_median_task'] = _spread([p['cpu_ratio_median'] for p in pairs])
        out['paired_run_thread_cpu_ratio'] = _spread([p['thread_cpu_ratio_sum'] for p in pairs])
        out['paired_run_wall_ratio'] = _spread([p['wall_ratio_sum'] for p in pairs])
        own = [100.0 * (r['wall_s'] - r['runs_s'] - r['roads_s']) / (r['runs_s'] + r['roads_s']) for r in one]
        out['engine_own_cost_percent'] = _spread(own)
        # the engine's overhead per task: its own cost plus what a run loses inside a worker (CPU, paired)
        out['engine_overhead_paired_percent'] = _spread(
            [o + 100.0 * (p['cpu_ratio_sum'] - 1.0) for o, p in zip(own, pairs)])
        out['engine_overhead_paired_percent_target'] = 5.0
        out['engine_overhead_paired_percent_met'] = out['engine_overhead_paired_percent']['median'] < 5.0
    # where the 1-worker study's time goes (medians): closed loops, road builds, the rest
    out['one_worker_runs_s'] = statistics.median(r['runs_s'] for r in one)
    out['one_worker_road_builds_s'] = statistics.median(r['roads_s'] for r in one)
    out['one_worker_rest_s'] = statistics.median(r['wall_s'] - r['runs_s'] - r['roads_s'] for r in one)
    out['roads'] = one[0]['roads']
    if scaling:
        out['two_workers_both_used'] = all(r['workers_used'] == 2 for r in two)
    out['load_average_1min'] = _spread(loads)
    return out


if __name__ == '__main__':
    for key, value in bench_study().items():
        print(f'{key}: {value}')
