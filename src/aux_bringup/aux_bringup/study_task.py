"""
A fleet study's work on a worker: the keys, the road build and the closed-loop run of one task.

Two kinds of Dask task (aux_bringup.study submits them): :func:`build_road_task`, one per distinct
road (the route simulated at the task's ambient and gross mass, written once as a road bag in the
road cache under its content key, :func:`road_key`), and :func:`run_task`, one per closed-loop run,
which depends on its road's task. A worker process keeps the last few roads it read in memory and,
through ``aux_controller.factory.shared_solver``, the optimal controller's solvers: neither is built
twice in one process. Neither task raises; a failure is a result with its one-line error. The
design and the measured costs: doc/studies.md, sections 3 and 6. Pure computation, no rclpy.
"""
from __future__ import annotations

import hashlib
import json
import os
import pathlib
import shutil
import socket
import tempfile
import time
import traceback

from aux_bringup.study_grid import canonical_json

PACKAGES = ('aux_common', 'aux_truck', 'aux_plant', 'aux_predictor', 'aux_controller', 'aux_bringup')
SOFTWARE_VERSION = '0.2.0'


class StudyError(RuntimeError):
    """A study that cannot run (the cluster, the output directory, a road); the message is one line."""


# ------------------------------------------------------------------------------------------------
# Keys

def code_version() -> dict:
    """The hash of every file of the six packages (sources, data, config) and the git commit when there is one."""
    import importlib
    from aux_common.config import package_file
    h = hashlib.sha256()
    for name in PACKAGES:
        module = importlib.import_module(name)
        pkg_dir = pathlib.Path(module.__file__).resolve().parent
        roots = [pkg_dir]
        config = package_file(name, 'config', module.__file__)
        if config.is_dir():
            roots.append(config.resolve())
        for root in roots:
            for f in sorted(root.rglob('*')):
                if f.is_file() and '__pycache__' not in f.parts and f.suffix != '.pyc':
                    h.update(f.relative_to(root).as_posix().encode())
                    h.update(f.read_bytes())
    digest = h.hexdigest()
    return {'hash': digest, 'version': f'aux-stack {SOFTWARE_VERSION} ({digest[:12]})', 'git': _git_commit()}


def _git_commit() -> str | None:
    import subprocess
    here = pathlib.Path(__file__).resolve().parent
    try:
        out = subprocess.run(['git', '-C', str(here), 'rev-parse', 'HEAD'], capture_output=True, text=True,
                             timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def task_key(task: dict, code_hash: str) -> str:
    """The task's key: its physical inputs and the code version (labels and weights do not count)."""
    return 'task-' + hashlib.sha256(canonical_json([task['physics'], code_hash]).encode()).hexdigest()[:24]


def road_key(task: dict, code_hash: str) -> str:
    """The road's key: route file, mission, ambient, gross mass, vehicle, driver and the code version."""
    p = task['physics']
    parts = [p['route_sha256'], p['mission'], p['ambient_degc'], p['gross_mass_kg'], p['vehicle'], p['driver'],
             code_hash]
    return 'road-' + hashlib.sha256(canonical_json(parts).encode()).hexdigest()[:24]


def _one_line(exc: BaseException) -> str:
    lines = [ln for ln in traceback.format_exception_only(type(exc), exc)[-1].splitlines() if ln.strip()]
    return lines[-1] if lines else repr(exc)


# ------------------------------------------------------------------------------------------------
# The road

def _vehicle(task: dict):
    from aux_truck.vehicle import load_vehicle
    base = load_vehicle() if task['vehicle'] == 'generic_40t' else load_vehicle(task['vehicle'])
    return base.at_mass(float(task['gross_mass_kg']), task['mission'])


def road_summary(route, trace, vehicle) -> dict:
    """The road's own figures: distance, duration, the truck's fuel, and the seven auxiliaries' Table 1 (new set)."""
    from aux_truck.audit import audit_trace
    from aux_truck.simulation import trace_fuel_l_per_100km
    table1 = audit_trace(trace, 'new', vehicle, route.name)
    return {'distance_km': table1['distance_km'], 'duration_s': table1['duration_s'],
            'truck_fuel_l_per_100km': trace_fuel_l_per_100km(trace, vehicle),
            'table1_aux_power_kw': table1['mean_aux_power_kw'],
            'table1_aux_fuel_l_per_100km': table1['aux_fuel_l_per_100km'],
            'table1_r_aux_percent': table1['r_aux_percent'],
            'fuel_cut_share': float(1.0 - trace.fuel_injected.mean())}


def build_road(task: dict, code_hash: str, cache_dir) -> tuple[pathlib.Path, dict]:
    """
    The task's road bag in the cache (made when missing) and its summary (``road_build_s``: the build's time).

    A road is one Dask task, so one study builds it once. Two studies (or a task run without its road
    task) that make the same road at once each write into a private directory and rename it into
    place; the second finds it there and keeps the first's (the content is the same).
    """
    from aux_common.road_bag import write_road_bag
    from aux_truck.routes import load_route
    from aux_truck.simulation import simulate_route
    key = road_key(task, code_hash)
    final = pathlib.Path(cache_dir) / key
    meta = final / 'road.json'
    if meta.is_file():
        return final, json.loads(meta.read_text())
    t0 = time.perf_counter()
    from aux_bringup.study_grid import file_sha256, route_file
    if file_sha256(route_file(task['route_source'])) != task['physics']['route_sha256']:
        raise StudyError(f"{task['route_source']}: the route file changed since the study was read; run it again")
    route = load_route(task['route_source'])
    vehicle = _vehicle(task)
    trace = simulate_route(route, vehicle, ambient_temp_degc=float(task['ambient_degc']), driver=task['driver'])
    summary = road_summary(route, trace, vehicle)
    summary.update({'road_key': key, 'gross_mass_kg': vehicle.mass_kg, 'ambient_degc': float(task['ambient_degc']),
                    'route': route.name, 'vehicle': vehicle.name, 'driver': task['driver']})
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix=f'.{key}-', dir=final.parent))
    try:
        write_road_bag(route, trace, tmp / 'bag')
        summary['road_build_s'] = time.perf_counter() - t0
        (tmp / 'road.json').write_text(json.dumps(summary, indent=1))
        try:
            os.rename(tmp, final)
        except OSError:
            if not meta.is_file():
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return final, json.loads(meta.read_text())


def build_road_task(task: dict, code_hash: str, cache_dir: str) -> dict:
    """The road's Dask task: ``{'road_key', 'path', 'summary', 'error'}``; never raises (the runs record the error)."""
    key = road_key(task, code_hash)
    try:
        path, summary = build_road(task, code_hash, cache_dir)
    except Exception as exc:  # noqa: BLE001 - every run on this road records the failure
        return {'road_key': key, 'path': None, 'summary': None, 'error': _one_line(exc)}
    return {'road_key': key, 'path': str(path), 'summary': summary, 'error': None}


_ROADS: dict = {}      # per worker process: (road key, step) -> (RoadData, Route or None, road summary); the last few
_ROADS_KEPT = 4


def _road(task: dict, code_hash: str, cache_dir, step_s: float, built: dict | None = None):
    """The task's road on the controller's grid: from this process's memory, the cache, or built now."""
    from aux_bringup.closed_loop import read_road
    from aux_truck.routes import load_route
    key = (road_key(task, code_hash), step_s)
    if key not in _ROADS:
        if built is None:
            path, summary = build_road(task, code_hash, cache_dir)
        else:
            path, summary = pathlib.Path(built['path']), built['summary']
        road = read_road(path / 'bag', step_s)
        while len(_ROADS) >= _ROADS_KEPT:
            _ROADS.pop(next(iter(_ROADS)))
        _ROADS[key] = (road, None, summary)
    road, route, summary = _ROADS[key]
    if task['predictor'] == 'map' and route is None:
        route = load_route(task['route_source'])
        _ROADS[key] = (road, route, summary)
    return road, route, summary


# ------------------------------------------------------------------------------------------------
# The run

class _RoadFailed(RuntimeError):
    """The road's task failed; the message is its error line, recorded as it is."""


def run_task(task: dict, code_hash: str, cache_dir: str, software_version: str, road: dict | None = None) -> dict:
    """
    One task: the closed loop on its road. Never raises: a failure is a result with its error.

    ``road`` is the result of the road's task (:func:`build_road_task`, Dask passes it in); without it
    the task finds or builds its road itself. The result holds the inputs, the run summary, the road's
    figures, wall and CPU time, the worker and the software version.
    """
    t0, c0, tc0 = time.perf_counter(), time.process_time(), time.thread_time()
    record = {'key': task_key(task, code_hash), 'inputs': {k: v for k, v in task.items() if k != 'physics'},
              'software_version': software_version, 'worker': f'{socket.gethostname()}:{os.getpid()}'}
    try:
        if road is not None and road['error'] is not None:
            raise _RoadFailed(road['error'])
        from aux_controller.factory import drive_variant, fitted_model, load_settings
        files = task['electrical_files']
        changes = dict(task['settings'])
        if task['horizon_s'] is not None:
            changes.update(horizon_s=task['horizon_s'], control_horizon_s=task['control_horizon_s'])
        settings = load_settings(files.get('controller_config'), **changes)
        road_data, route, summary = _road(task, code_hash, cache_dir, settings.problem.step_s, road)
        plant_file = files.get(f'plant_{drive_variant(task["controller"])}')
        truth = task['plant'] == 'truth'
        params = fitted_model(files.get('control_model')) if truth else None
        from aux_bringup.closed_loop import run_closed_loop
        run = run_closed_loop(road_data, task['controller'], settings, params=params,
                              predictor=task['predictor'] or 'oracle', plant=task['plant'], record=True,
                              map_route=route, plant_params=plant_file if truth else None, reuse_solver=True)
        # record=True: the per-step outputs run_route's operating points come from (the summary's
        # 'coolant_side' and 'electrical', the table's OPERATING_POINTS columns); no bag is written.
        s = dict(run['summary'])
        inputs = s.pop('inputs')
        s['solver'] = inputs.get('solver')
        s['drive_variant'] = inputs.get('drive_variant')
        s['plant_label'] = inputs.get('plant')
        record.update(status='ok', summary=s, road=summary, error=None)
    except Exception as exc:  # noqa: BLE001 - the study records the failure and goes on
        error = str(exc) if isinstance(exc, _RoadFailed) else _one_line(exc)
        record.update(status='failed', summary=None, road=None, error=error)
    record['wall_s'] = time.perf_counter() - t0
    record['cpu_s'] = time.process_time() - c0   # the process's: in a worker, its other threads' too
    record['thread_cpu_s'] = time.thread_time() - tc0   # the task's own thread
    return record
