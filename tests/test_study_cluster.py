"""
A fleet study on a real Dask cluster: a scheduler and two workers started as separate processes on localhost.

The same small study gives the same table through the cluster as on the embedded local cluster, and
a worker killed while it runs a task loses no task and duplicates none (the study completes, every
task key once). Tasks are tiny (a 6-minute route, rule-based and traditional controllers).
"""
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
import yaml

pytestmark = pytest.mark.slow


def _route_file(directory):
    from aux_common.signals import Route
    from aux_truck.routes import write_route_csv
    d = np.arange(0.0, 8001.0, 100.0)
    grade = np.where((d >= 1000) & (d < 3000), 0.04, np.where((d >= 4000) & (d < 6000), -0.05, 0.0))
    alt = 200.0 + np.concatenate([[0.0], np.cumsum(grade[:-1] * 100.0)])
    write_route_csv(Route(name='hill', distance_m=d, altitude_m=alt, grade=grade,
                          speed_limit_mps=np.full(d.size, 80 / 3.6), stop_duration_s=np.zeros(d.size),
                          provenance='synthetic test route'), pathlib.Path(directory) / 'hill.csv')


def _spec(directory, ambients):
    _route_file(directory)
    path = pathlib.Path(directory) / 'study.yaml'
    path.write_text(yaml.safe_dump({'name': 'cluster', 'routes': [{'route': 'hill.csv', 'mission': 'long_haul'}],
                                    'ambient': {'values_degc': ambients}, 'payload': ['low', 'full'],
                                    'controllers': ['rule_based'], 'plant': 'truth'}))
    return path


def _cmd(spec, out, *extra):
    return [sys.executable, '-m', 'aux_bringup.study', '--spec', str(spec), '--output', str(out), '--no-progress',
            '--no-report', *extra]


def _stop(proc):
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


@pytest.fixture()
def cluster(tmp_path):
    """A dask scheduler and two dask workers (no nanny: a killed worker stays dead), each its own process."""
    from distributed import Client
    scheduler_file = tmp_path / 'scheduler.json'
    logs = tmp_path / 'logs'
    logs.mkdir()
    procs = []

    def start(name, args):
        out = open(logs / f'{name}.log', 'w')
        proc = subprocess.Popen([sys.executable, '-m', *args], stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)
        procs.append(proc)
        return proc

    start('scheduler', ['distributed.cli.dask_scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
                        '--scheduler-file', str(scheduler_file)])
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())['address']
        workers = [start(f'worker{i}', ['distributed.cli.dask_worker', address, '--nthreads', '1', '--no-nanny',
                                        '--name', f'w{i}', '--death-timeout', '60'])
                   for i in range(2)]
        with Client(address, timeout='30s') as client:
            client.wait_for_workers(2, timeout=120)
        yield address, workers
    finally:
        for proc in procs:
            _stop(proc)


def test_cluster_gives_the_table_of_the_local_cluster(tmp_path, cluster):
    from aux_bringup.study_report import same_results
    address, _ = cluster
    spec = _spec(tmp_path, [10.0, 30.0])
    remote = subprocess.run(_cmd(spec, tmp_path / 'remote', '--scheduler', address), capture_output=True, text=True,
                            timeout=600)
    assert remote.returncode == 0, remote.stderr
    assert f'workers at {address}' in remote.stdout
    local = subprocess.run(_cmd(spec, tmp_path / 'local', '--workers', '2'), capture_output=True, text=True,
                           timeout=600)
    assert local.returncode == 0, local.stderr
    a = pd.read_parquet(tmp_path / 'remote' / 'results.parquet')
    b = pd.read_parquet(tmp_path / 'local' / 'results.parquet')
    assert len(a) == 8 and (a['status'] == 'ok').all()
    assert same_results(a, b)
    # both cluster workers took part
    assert a['worker'].nunique() == 2


def test_worker_killed_mid_study_loses_and_duplicates_no_task(tmp_path, cluster):
    from distributed import Client
    address, workers = cluster
    spec = _spec(tmp_path, [0.0, 10.0, 20.0, 30.0, 40.0])
    out = tmp_path / 'out'
    proc = subprocess.Popen(_cmd(spec, out, '--scheduler', address), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    killed_task = None
    try:
        with Client(address, timeout='30s') as client:
            victim = workers[0]
            victim_address = next(a for a, pid in client.run(os.getpid).items() if pid == victim.pid)
            deadline = time.monotonic() + 300
            while time.monotonic() < deadline and killed_task is None:
                keys = client.processing().get(victim_address, ())
                if keys:
                    killed_task = sorted(keys)[0]
                    victim.send_signal(signal.SIGKILL)   # while it runs a task
                    break
                time.sleep(0.05)
        assert killed_task is not None, 'no task ever ran on the worker to kill'
        victim.wait(timeout=30)
        stdout, stderr = proc.communicate(timeout=600)
    finally:
        _stop(proc)
    assert proc.returncode == 0, stderr
    table = pd.read_parquet(out / 'results.parquet')
    assert len(table) == 20 and table['task_key'].is_unique
    assert (table['status'] == 'ok').all(), table[table['status'] != 'ok'][['task_key', 'error']]
    files = sorted(p.name for p in (out / 'tasks').glob('task-*.json'))
    assert files == sorted(k + '.json' for k in table['task_key'])
    # the task the killed worker was running was run again by the other worker
    row = table[table['task_key'] == killed_task]
    assert len(row) == 1 and not row['worker'].iloc[0].endswith(f':{workers[0].pid}')
