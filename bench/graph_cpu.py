"""
Where a graph run's CPU goes, process by process and thread by thread (doc/architecture.md, "Where the cores go").

Runs `run_graph` on a road bag and samples /proc every 0.2 s for the processes it started (their
threads' user and system time), keeping each thread's last reading before it exits; prints a table of
the processes (main thread, DDS threads, total) with the run's wall time and phases. The graph is
CPU-bound on two cores, so CPU any node saves shortens the run although most nodes are off the step's
critical path.

    python bench/graph_cpu.py --bag bags/koblenz_trier --controller rule_based
"""
from __future__ import annotations

import argparse
import os
import pathlib
import sys
import tempfile
import threading

from node_cpu import family, process_stats, read_stat   # bench/node_cpu.py

NODES = ('aux_bringup/play', 'aux_plant/plant', 'aux_controller/controller', 'aux_predictor/predictor',
         'aux_bringup/record')


def _sample(readings: dict) -> None:
    for pid in family(os.getpid(), process_stats()) - {os.getpid()}:
        try:
            with open(f'/proc/{pid}/cmdline', 'rb') as f:
                cmd = f.read().replace(b'\0', b' ').decode(errors='replace')
            tids = os.listdir(f'/proc/{pid}/task')
        except OSError:
            continue   # gone between the listing and the read: its last reading stays
        node = next((n.split('/')[1] for n in NODES if f'lib/{n} ' in cmd or cmd.rstrip().endswith(f'lib/{n}')),
                    None)
        if node is None:
            continue
        for tid in tids:
            st = read_stat(f'/proc/{pid}/task/{tid}/stat')
            if st is not None:
                readings[node, pid, int(tid)] = (st[0], st[2])


def table(readings: dict) -> list[tuple[str, float, float, float]]:
    """Per node: main thread, DDS threads (names starting 'dds.'), every thread [s of CPU]."""
    rows = {}
    for (node, pid, tid), (name, cpu_s) in readings.items():
        main, dds, total = rows.get(node, (0.0, 0.0, 0.0))
        rows[node] = (main + (cpu_s if tid == pid else 0.0), dds + (cpu_s if name.startswith('dds.') else 0.0),
                      total + cpu_s)
    return [(node, *rows[node]) for node in sorted(rows, key=lambda n: -rows[n][2])]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--bag', default='bags/koblenz_trier')
    parser.add_argument('--controller', choices=['optimal', 'rule_based', 'traditional'], default='rule_based')
    parser.add_argument('--param', action='append', default=[], help='NODE:NAME:=VALUE, as run_graph takes it')
    parser.add_argument('--output', help="keep the run's results bag and logs in this directory (default: a "
                                         'temporary one, removed)')
    args = parser.parse_args(argv)
    from aux_bringup.graph import LOCKSTEP_WAIT_S, run_graph
    readings: dict = {}
    done = threading.Event()

    def sampler():
        while not done.wait(0.2):
            _sample(readings)

    thread = threading.Thread(target=sampler, daemon=True)
    with tempfile.TemporaryDirectory() as tmp:
        ns = argparse.Namespace(bag=str(pathlib.Path(args.bag)), controller=args.controller, solver='nlp',
                                predictor='oracle', horizon_s=600.0, control_horizon_s=100.0,
                                output=args.output or tmp,
                                no_progress=True, initial_coolant_temp_degc=85.0, initial_soc=0.55,
                                time_budget_s=None, lockstep_wait_s=LOCKSTEP_WAIT_S, param=args.param, json=None)
        thread.start()
        try:
            summary = run_graph(ns)
        finally:
            done.set()
            thread.join()
    phases = ', '.join(f'{k} {v:.2f}' for k, v in summary.get('wall_phases_s', {}).items())
    print(f'{args.controller} on {pathlib.Path(args.bag).name}: wall {summary["wall_s"]:.2f} s ({phases} s), '
          f'energy from the engine {summary["energy_from_engine_kwh"]:.6f} kWh')
    print(f'{"process":12s} {"main s":>8s} {"DDS s":>8s} {"all s":>8s}')
    rows = table(readings)
    for node, main_s, dds_s, total_s in rows:
        print(f'{node:12s} {main_s:8.2f} {dds_s:8.2f} {total_s:8.2f}')
    print(f'{"sum":12s} {sum(r[1] for r in rows):8.2f} {sum(r[2] for r in rows):8.2f} {sum(r[3] for r in rows):8.2f}'
          f'   (two cores over the wall time: {2 * summary["wall_s"]:.1f} s)')
    with open('/proc/loadavg') as f:
        print(f'load average at the end: {f.read().split()[0:3]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
