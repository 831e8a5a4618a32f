"""
The fleet-study engine and its command: a study's tasks on a Dask cluster, resumable, one result file per task.

Each distinct road of the study (aux_bringup.study_grid's tasks; the route simulated at the task's
ambient and gross mass) is one Dask task under its content key, which writes it once as a road bag
in the road cache; each closed-loop run (aux_bringup.closed_loop.run_closed_loop) is a Dask task that
depends on its road's (aux_bringup.study_task). The client submits the runs under their keys (the
task's inputs and the code version), writes each result as ``tasks/<key>.json`` when it arrives,
and skips the keys already there: a killed study restarts with only the missing tasks. A failing
task (an exception, or a worker that died with it more often than Dask allows) is recorded with its
error and the study goes on. At the end it writes the table (``results.parquet``, ``results.csv``:
one row per task). The design, its trade-offs and the measured figures: doc/studies.md. Pure
computation, no rclpy.
"""
from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import platform
import sys
import time

from aux_bringup.study_spec import StudySpec
from aux_bringup.study_task import build_road_task, code_version, road_key, run_task, StudyError, task_key

# Columns of the table that are measurements of the machine, not results: left out when two runs of
# a study are compared (tests), and by ``same_results``.
TIMING_COLUMNS = ('wall_s', 'cpu_s', 'thread_cpu_s', 'solve_time_ms_median', 'solve_time_ms_p99', 'solve_time_ms_max',
                  'worker', 'road_build_s')


# Dask settings of the embedded cluster: no stack profiling, slower ticks and monitors than Dask's defaults
# (doc/studies.md, section 3). For a cluster of your own, set them in its Dask configuration.
ENGINE_CONFIG = {'distributed.worker.profile.enabled': False, 'distributed.admin.system-monitor.interval': '5s',
                 'distributed.admin.tick.interval': '500ms', 'distributed.admin.tick.limit': '30s',
                 'distributed.scheduler.work-stealing-interval': '1s',
                 'distributed.worker.memory.monitor-interval': '1s'}
POLL_S = 2.0   # [s] the progress bar's refresh of the running count


# ------------------------------------------------------------------------------------------------
# The client

@dataclasses.dataclass
class StudyRun:
    """What a study run did: tasks in the study, run now, taken from earlier runs, failed; the table's paths."""

    total: int
    ran: int
    reused: int
    failed: int
    table_parquet: pathlib.Path
    table_csv: pathlib.Path
    wall_s: float


def _write_json_atomic(path: pathlib.Path, obj) -> None:
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    tmp.write_text(json.dumps(obj, indent=1, default=float))
    os.replace(tmp, path)


def connect(scheduler: str | None, workers: int | None):
    """A Dask client: on an existing cluster (``scheduler`` address) or on an embedded LocalCluster."""
    from distributed import Client, LocalCluster
    if scheduler is not None:
        try:
            return Client(scheduler, timeout='10s'), None
        except (OSError, TimeoutError) as exc:
            raise StudyError(f'scheduler {scheduler}: cannot connect ({type(exc).__name__}: '
                             f'{str(exc).splitlines()[0] if str(exc) else "no answer"})') from None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=':0',
                           silence_logs=50)
    return Client(cluster), cluster


def dashboard_address(client) -> str | None:
    """The dashboard's address when it is served (bokeh installed), else None."""
    try:
        import bokeh  # noqa: F401 - the dashboard needs it
    except ImportError:
        return None
    try:
        link = client.dashboard_link
    except Exception:  # noqa: BLE001 - no dashboard on this scheduler
        return None
    return link or None


def _priority(task: dict, road_duration_s: dict) -> float:
    """Longer tasks first (the optimal controller costs about ten times the others per simulated second)."""
    factor = 10.0 if task['controller'] in ('optimal', 'clairvoyant') else 1.0
    return road_duration_s.get(task['route'], 1.0) * factor


def _submit(client, missing, keyed, version, cache_dir) -> tuple[dict, dict]:
    """
    Submit each missing run, and once each road they need as a task of its own.

    Returns the futures of the runs by task key and of the roads by road key (the client holds them
    to the study's end). A road's task runs before every other task (its priority is above theirs:
    the runs wait for it) and before the roads of shorter runs; a run depends on its road's future,
    so Dask passes it the road's result.
    """
    durations = _road_durations(keyed)
    order = sorted(missing, key=lambda k: -_priority(keyed[k], durations))
    top = max(_priority(keyed[k], durations) for k in missing)
    roads, futures = {}, {}
    for key in order:
        task = keyed[key]
        rk = road_key(task, version['hash'])
        priority = _priority(task, durations)
        if rk not in roads:
            roads[rk] = client.submit(build_road_task, task, version['hash'], str(cache_dir), key=rk, pure=False,
                                      priority=2.0 * top + priority)
        futures[key] = client.submit(run_task, task, version['hash'], str(cache_dir), version['version'], roads[rk],
                                     key=key, pure=False, priority=priority)
    return futures, roads


def run_study(spec: StudySpec, output_dir, scheduler: str | None = None, workers: int | None = None,
              progress: bool = True, retry_failed: bool = False, log=print) -> StudyRun:
    """
    Run the study's missing tasks and write the table; returns what was done.

    ``output_dir`` receives ``tasks/<key>.json``, ``results.parquet``, ``results.csv`` and
    ``study.json``; the road cache is the spec's ``road_cache`` or ``<output_dir>/roads``.
    """
    from aux_bringup.study_grid import expand_tasks
    t_start = time.perf_counter()
    out = pathlib.Path(output_dir)
    tasks_dir = out / 'tasks'
    try:
        tasks_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StudyError(f'{out}: cannot create the output directory: {exc.strerror}') from None
    cache_dir = pathlib.Path(spec.road_cache) if spec.road_cache else out / 'roads'
    version = code_version()
    tasks = expand_tasks(spec)
    keyed = {}
    for task in tasks:
        keyed.setdefault(task_key(task, version['hash']), task)
    done = {}
    for key in keyed:
        path = tasks_dir / f'{key}.json'
        if path.is_file():
            try:
                rec = json.loads(path.read_text())
            except ValueError:
                continue      # a half-written file of a killed run: run the task again
            if rec.get('status') == 'ok' or not retry_failed:
                done[key] = rec
    missing = [k for k in keyed if k not in done]
    _write_json_atomic(out / 'study.json', {'name': spec.name, 'spec': spec.path, 'code_version': version,
                                            'tasks': len(keyed), 'host': platform.node(),
                                            'started': time.strftime('%Y-%m-%dT%H:%M:%S')})
    log(f'study {spec.name}: {len(keyed)} tasks, {len(done)} done before, {len(missing)} to run')
    ran = failed = 0
    if missing:
        ran, failed = _run_missing(missing, keyed, version, cache_dir, tasks_dir, scheduler, workers, progress, log,
                                   done_before=len(done))
    failed_total = 0
    records = []
    for key in keyed:
        rec = json.loads((tasks_dir / f'{key}.json').read_text())
        failed_total += rec['status'] != 'ok'
        records.append(rec)
    from aux_bringup.study_report import results_table
    table = results_table(records)
    table.to_parquet(out / 'results.parquet', index=False)
    table.to_csv(out / 'results.csv', index=False)
    return StudyRun(len(keyed), ran, len(keyed) - len(missing), failed_total, out / 'results.parquet',
                    out / 'results.csv', time.perf_counter() - t_start)


def engine_config():
    """
    The context of ENGINE_CONFIG, with distributed's own defaults loaded first.

    Set before distributed is imported, the context would leave on exit a configuration without
    distributed's defaults, and the next study in the same process would fail in LocalCluster.
    """
    import dask
    import distributed  # noqa: F401 - loads distributed's configuration defaults
    return dask.config.set(ENGINE_CONFIG)


def _run_missing(missing, keyed, version, cache_dir, tasks_dir, scheduler, workers, progress, log, done_before=0):
    with engine_config():
        return _run_on_cluster(missing, keyed, version, cache_dir, tasks_dir, scheduler, workers, progress, log,
                               done_before)


def _run_on_cluster(missing, keyed, version, cache_dir, tasks_dir, scheduler, workers, progress, log, done_before):
    from distributed import wait
    from aux_bringup.progress import TaskProgress
    client, cluster = connect(scheduler, workers)
    ran = failed = 0
    try:
        link = dashboard_address(client)
        log(f'dask: {len(client.scheduler_info()["workers"])} workers at {client.scheduler.address}'
            + (f', dashboard {link}' if link else ', no dashboard (bokeh not installed)'))
        futures, roads = _submit(client, missing, keyed, version, cache_dir)
        pending = set(futures.values())
        bar = TaskProgress(sys.stderr, len(keyed), initial=done_before, enabled=progress)
        try:
            while pending:
                try:
                    finished, pending = wait(pending, timeout=POLL_S if progress else None,
                                             return_when='FIRST_COMPLETED')
                except TimeoutError:     # nothing finished: refresh the bar's counts
                    finished = set()
                for fut in finished:
                    rec = _result_of(fut, keyed[fut.key], version['version'])
                    _write_json_atomic(tasks_dir / f'{fut.key}.json', rec)
                    ran += 1
                    failed += rec['status'] != 'ok'
                    bar.finished(rec['status'] != 'ok')
                    fut.release()
                if progress:
                    bar.set_running(_running(client, pending))
        finally:
            bar.close()
            roads.clear()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return ran, failed


def _result_of(fut, task, software_version) -> dict:
    """A finished future's record; a task Dask gave up on (its workers died with it) becomes a failure."""
    try:
        return fut.result()
    except Exception as exc:  # noqa: BLE001 - KilledWorker and the like: recorded, the study goes on
        text = str(exc).splitlines()[0] if str(exc) else ''
        return {'key': fut.key, 'inputs': {k: v for k, v in task.items() if k != 'physics'}, 'status': 'failed',
                'summary': None, 'road': None, 'error': f'{type(exc).__name__}: {text}', 'wall_s': None,
                'cpu_s': None, 'thread_cpu_s': None, 'software_version': software_version, 'worker': None}


def _running(client, pending) -> int:
    """Tasks executing now: per worker the scheduler's processing set (queued ones too), at most its threads."""
    keys = {f.key for f in pending}
    try:
        processing = client.processing()
        threads = client.nthreads()
    except Exception:  # noqa: BLE001 - the count is for the bar only
        return 0
    return sum(min(sum(1 for k in ks if k in keys), threads.get(w, 1)) for w, ks in processing.items())


def _road_durations(keyed) -> dict:
    from aux_truck.routes import load_route
    out = {}
    for task in keyed.values():
        if task['route'] not in out:
            route = load_route(task['route_source'])
            out[task['route']] = route.length_m / max(float(route.speed_limit_mps.mean()), 1.0)
    return out


# ------------------------------------------------------------------------------------------------
# The command

def add_cluster_arguments(ap) -> None:
    """``--scheduler ADDRESS | --workers N``: where a command's Dask tasks run (study, sensitivity)."""
    where = ap.add_mutually_exclusive_group()
    where.add_argument('--scheduler', default=None, metavar='ADDRESS',
                       help='run on an existing Dask cluster (tcp://HOST:PORT) instead of a local one')
    where.add_argument('--workers', type=int, default=None,
                       help='worker processes of the local cluster (default: the number of cores)')


def build_parser():
    from aux_common.cli import parser
    ap = parser('aux_bringup', 'study', 'A fleet study: many closed-loop runs on a Dask cluster, resumable, with its '
                                        'table and report (doc/studies.md).')
    ap.add_argument('--spec', required=True, help='the study file (YAML; doc/studies.md)')
    ap.add_argument('--output', default=None, help='results directory (default: results/studies/<name>)')
    add_cluster_arguments(ap)
    ap.add_argument('--retry-failed', action='store_true', help='run the tasks that failed before again')
    ap.add_argument('--no-progress', action='store_true', help='no progress bar')
    ap.add_argument('--no-report', action='store_true', help='write the table only, not the report')
    ap.add_argument('--no-crosscheck', action='store_true', help='leave the VECTO cross-check out of the report')
    return ap


def main(argv=None) -> int:
    """``ros2 run aux_bringup study --spec STUDY.yaml``: bad input ends with one line on stderr and status 2."""
    import sys
    from aux_bringup.study_grid import expand_tasks
    from aux_bringup.study_spec import load_spec, StudySpecError
    args = build_parser().parse_args(argv)
    try:
        if args.workers is not None and not 1 <= args.workers <= 512:
            raise StudyError(f'--workers {args.workers}: must be 1..512')
        spec = load_spec(args.spec)
        expand_tasks(spec)        # every task's inputs checked before the cluster starts
        out = pathlib.Path(args.output or pathlib.Path('results') / 'studies' / spec.name)
        if args.scheduler is not None:
            check_scheduler(args.scheduler)
        run = run_study(spec, out, scheduler=args.scheduler, workers=args.workers, progress=not args.no_progress,
                        retry_failed=args.retry_failed)
        print(f'study {spec.name}: {run.total} tasks ({run.ran} run now, {run.reused} from earlier runs), '
              f'{run.failed} failed, {run.wall_s:.0f} s')
        print(f'table: {run.table_parquet}  {run.table_csv}')
        if not args.no_report:
            import pandas as pd
            from aux_bringup.study_report import write_report
            md = write_report(pd.read_parquet(run.table_parquet), out, spec, run, code_version(),
                              crosscheck=not args.no_crosscheck)
            print(f'report: {md}')
    except (StudySpecError, StudyError) as exc:
        print(f'study: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:
        print(f'study: {exc.filename or ""}: {exc.strerror or exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('study: interrupted; the finished tasks are kept, run the same command again to go on', file=sys.stderr)
        return 130
    return 0


def check_scheduler(address: str) -> None:
    """One line when the scheduler cannot be reached, before any task is submitted (5 s at most)."""
    import asyncio
    from distributed.comm import connect as comm_connect
    from distributed.comm.addressing import parse_address

    try:
        parse_address(address, strict=True)
    except ValueError as exc:
        raise StudyError(f'scheduler {address}: not an address ({exc})') from None

    async def probe():
        comm = await comm_connect(address, timeout=5)
        await comm.close()

    try:
        asyncio.run(probe())
    except ValueError as exc:
        raise StudyError(f'scheduler {address}: not an address ({exc})') from None
    except (OSError, TimeoutError, asyncio.TimeoutError) as exc:
        raise StudyError(f'scheduler {address}: cannot connect ({type(exc).__name__}: '
                         f'{(str(exc).splitlines() or ["no answer"])[0]})') from None


if __name__ == '__main__':
    sys.exit(main())
