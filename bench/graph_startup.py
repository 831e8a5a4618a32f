"""
Where the graph's start-up goes: per process, from its spawn to its "ready" line and to the first step.

Starts the five processes as run_graph does (`ros2 run`, the same command lines and environment,
aux_bringup.graph.graph_env) with AUX_STARTUP_TRACE set, records the wall time of each spawn, and
reads back each process's marks (aux_common.node_util.startup_mark: imports done, node constructed -
the player: bag loaded, node constructed - and its readers matched), the player's first step, and
each process's CPU time (the `ros2 run` stand-in and the node's interpreter, from /proc) when the
first step is played. Then stops the graph as run_graph does. Times in seconds after the first spawn.
With --import-times each interpreter also writes `-X importtime` to its log, and the table gives each
process's import total and its largest top-level imports (the import times then include the tracing).

    python bench/graph_startup.py --bag bags/koblenz_trier --controller rule_based --repeats 3
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import re
import subprocess
import sys
import time

MARK = re.compile(r'^\[startup\] (\w+) (\d+\.\d+)$')
MARKS = ('imported', 'loaded', 'constructed', 'matched')
IMPORT = re.compile(r'^import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)')


def _cpu_s(pid: int) -> float:
    """CPU time [s] (utime + stime) of a process and its live children (the stand-in's node interpreter)."""
    tck = os.sysconf('SC_CLK_TCK')
    total = 0.0
    try:
        fields = pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        total += (int(fields[11]) + int(fields[12])) / tck
        children = pathlib.Path(f'/proc/{pid}/task/{pid}/children').read_text().split()
    except (OSError, IndexError, ValueError):
        return total
    return total + sum(_cpu_s(int(c)) for c in children)


def _imports(log_text: str) -> tuple[float, list[tuple[str, float]]]:
    """Total and the largest top-level imports [s] from `-X importtime` lines (cumulative, per interpreter)."""
    top = {}
    for line in log_text.splitlines():
        m = IMPORT.match(line)
        if m and len(m.group(3)) == 1:   # one space of indent: a top-level import
            top[m.group(4)] = top.get(m.group(4), 0.0) + int(m.group(2)) / 1e6
    return sum(top.values()), sorted(top.items(), key=lambda kv: -kv[1])[:4]


def one_run(bag, controller, out: pathlib.Path, import_times: bool) -> dict:
    from domain_coordinator import domain_id
    from aux_bringup.graph import graph_env, LOCKSTEP_WAIT_S, node_commands, stop
    ns = argparse.Namespace(controller=controller, solver='nlp', predictor='oracle', horizon_s=600.0,
                            control_horizon_s=100.0, time_budget_s=None, initial_coolant_temp_degc=85.0,
                            initial_soc=0.55, lockstep_wait_s=LOCKSTEP_WAIT_S, param=None)
    if out.exists():
        import shutil
        shutil.rmtree(out)
    out.mkdir(parents=True)
    cmds = node_commands(ns, pathlib.Path(bag).resolve(), out / 'results')
    logs = {name: out / f'{name}.log' for name in cmds}
    procs, spawn = {}, {}
    row = {'load_1min': os.getloadavg()[0]}
    with domain_id() as dom:
        env = dict(graph_env(dom), AUX_STARTUP_TRACE='1')
        if import_times:
            env['PYTHONPROFILEIMPORTTIME'] = '1'
        try:
            t0 = time.time()
            for name in ('recorder', 'plant', 'predictor', 'controller', 'player'):
                spawn[name] = time.time() - t0
                procs[name] = subprocess.Popen(cmds[name], env=env, stdout=open(logs[name], 'w'),
                                               stderr=subprocess.STDOUT)
            deadline = time.monotonic() + 300
            while '[play] 1/' not in logs['player'].read_text(errors='replace'):
                if time.monotonic() > deadline or procs['player'].poll() is not None:
                    raise RuntimeError(f'{out}: no first step (log {logs["player"]})')
                time.sleep(0.01)
            row['first_step_s'] = time.time() - t0
            row['cpu_s'] = {name: _cpu_s(p.pid) for name, p in procs.items()}
        finally:
            stop(procs, ['player', 'controller', 'predictor', 'plant'])
            stop(procs, ['recorder'])
    row['spawn_s'] = spawn
    row['marks_s'] = {name: {m.group(1): float(m.group(2)) - t0 for m in map(MARK.match, logs[name].read_text(
        errors='replace').splitlines()) if m} for name in cmds}
    if import_times:
        row['imports'] = {name: _imports(logs[name].read_text(errors='replace')) for name in cmds}
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--bag', default='bags/koblenz_trier', help='road bag')
    parser.add_argument('--controller', choices=['optimal', 'rule_based', 'traditional'], default='rule_based')
    parser.add_argument('--repeats', type=int, default=1, help='runs')
    parser.add_argument('--import-times', action='store_true', help="also each process's -X importtime")
    parser.add_argument('--output', default='results/graph_startup', help='directory for the logs')
    args = parser.parse_args(argv)
    if not (pathlib.Path(args.bag) / 'metadata.yaml').is_file():
        print(f'graph_startup: --bag {args.bag}: not a rosbag2 bag (no metadata.yaml)', file=sys.stderr)
        return 2
    if args.repeats < 1:
        print(f'graph_startup: --repeats must be at least 1, got {args.repeats}', file=sys.stderr)
        return 2
    rows = []
    for k in range(args.repeats):
        row = one_run(args.bag, args.controller, pathlib.Path(args.output).resolve() / f'run_{k}', args.import_times)
        rows.append(row)
        print(f'run {k}: first step {row["first_step_s"]:.2f} s after the first spawn, load {row["load_1min"]:.1f}')
        for name in ('recorder', 'plant', 'predictor', 'controller', 'player'):
            marks = row['marks_s'][name]
            text = f'  {name:<11}' + ''.join(f' {m} {marks[m]:5.2f}' for m in MARKS if m in marks)
            text += f'   CPU {row["cpu_s"][name]:5.2f} s'
            if args.import_times:
                total, top = row['imports'][name]
                text += f'   imports {total:5.2f} s (' + ', '.join(f'{m} {s:.2f}' for m, s in top) + ')'
            print(text, flush=True)
    out = pathlib.Path(args.output) / 'graph_startup.json'
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
