"""
How long each node of the graph takes to stop on SIGINT, idle and in the middle of a lockstep run.

Starts the graph's processes as run_graph does (`ros2 run`, its environment; the executor as
AUX_EXECUTOR selects, events by default), then sends SIGINT to one node at a time (controller,
predictor, plant, recorder; run_graph signals the first three together, the recorder after them)
and times until its process has exited (at most --timeout-s, then
SIGKILL). Idle: the nodes spinning with nothing to do (no player; no waits for readers). Mid-run:
the player in lockstep, the nodes signalled once it has played --steps steps (the player then waits
for answers that do not come; it is killed at the end). One line per node and repeat, then the
largest per node and phase (doc/sources.md, "Executors").

    AUX_EXECUTOR=events python bench/node_stop_times.py --bag bags/vecto_regional_delivery --repeats 3
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import time

NODES = ('controller', 'predictor', 'plant', 'recorder')   # one at a time, the recorder last
READY = {'plant': 'plant ready', 'predictor': 'ready', 'controller': 'ready', 'recorder': 'recording'}


def _without_reader_waits(cmd):
    out = []
    for arg in cmd:
        if out and out[-1] == '-p' and arg.startswith('wait_for_subscribers:='):
            out.pop()
            continue
        out.append(arg)
    return out


def _wait_for(predicate, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return predicate()


def one_run(bag: pathlib.Path, out: pathlib.Path, phase: str, steps: int, timeout_s: float) -> dict:
    from domain_coordinator import domain_id
    from aux_bringup.graph import graph_env, LOCKSTEP_WAIT_S, node_commands
    ns = argparse.Namespace(controller='rule_based', solver='nlp', predictor='oracle', horizon_s=600.0,
                            control_horizon_s=100.0, time_budget_s=None, initial_coolant_temp_degc=85.0,
                            initial_soc=0.55, lockstep_wait_s=LOCKSTEP_WAIT_S, param=None)
    out.mkdir(parents=True, exist_ok=True)
    cmds = node_commands(ns, bag, out / 'results')
    if phase == 'idle':
        cmds = {k: _without_reader_waits(v) for k, v in cmds.items()}
    logs = {name: out / f'{name}.log' for name in cmds}
    procs: dict[str, subprocess.Popen] = {}
    result = {}
    with domain_id() as dom:
        env = graph_env(dom)
        try:
            for name in ('recorder', 'plant', 'predictor', 'controller'):
                procs[name] = subprocess.Popen(cmds[name], env=env, stdout=open(logs[name], 'w'),
                                               stderr=subprocess.STDOUT)
            if phase == 'idle':
                if not _wait_for(lambda: all(READY[n] in logs[n].read_text() for n in NODES), 120):
                    raise RuntimeError(f'{out}: the nodes did not get ready within 120 s')
                time.sleep(2.0)
            else:
                procs['player'] = subprocess.Popen(cmds['player'], env=env, stdout=open(logs['player'], 'w'),
                                                   stderr=subprocess.STDOUT)
                pattern = re.compile(r'\[play\] (\d+)/\d+ steps')

                def played():
                    found = pattern.findall(logs['player'].read_text())
                    return int(found[-1]) if found else 0
                if not _wait_for(lambda: played() >= steps, 300):
                    raise RuntimeError(f'{out}: the player did not reach step {steps} within 300 s')
            for name in NODES:
                proc = procs[name]
                t0 = time.monotonic()
                proc.send_signal(signal.SIGINT)
                try:
                    rc = proc.wait(timeout=timeout_s)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    rc = f'killed after {timeout_s} s'
                result[name] = {'stop_s': time.monotonic() - t0, 'rc': rc}
        finally:
            for proc in procs.values():
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--bag', default='bags/vecto_regional_delivery', help='road bag')
    parser.add_argument('--repeats', type=int, default=3, help='runs per phase')
    parser.add_argument('--steps', type=int, default=300, help='mid-run: signal after this many played steps')
    parser.add_argument('--timeout-s', type=float, default=30.0, help='SIGKILL a node after this wait [s]')
    parser.add_argument('--output', default='results/node_stop_times', help='directory for the logs')
    args = parser.parse_args(argv)
    bag = pathlib.Path(args.bag).resolve()
    if not (bag / 'metadata.yaml').is_file():
        print(f'node_stop_times: --bag {args.bag}: not a rosbag2 bag (no metadata.yaml)', file=sys.stderr)
        return 2
    if args.repeats < 1 or args.steps < 1:
        print(f'node_stop_times: --repeats and --steps must be at least 1, got {args.repeats} and {args.steps}',
              file=sys.stderr)
        return 2
    from aux_common.node_util import executor_choice
    executor = executor_choice()
    rows = []
    for phase in ('idle', 'mid-run'):
        for k in range(args.repeats):
            load = os.getloadavg()[0]
            res = one_run(bag, pathlib.Path(args.output).resolve() / executor / f'{phase}_{k}', phase, args.steps,
                          args.timeout_s)
            for name, r in res.items():
                rows.append({'executor': executor, 'phase': phase, 'repeat': k, 'node': name, 'load_1min': load, **r})
                print(f'{executor:<7} {phase:<8} {k}  {name:<11} {r["stop_s"]:7.3f} s  rc {r["rc"]}  load {load:.1f}',
                      flush=True)
    for phase in ('idle', 'mid-run'):
        print(f'{executor} {phase}: largest ' + ', '.join(
            f'{n} {max(r["stop_s"] for r in rows if r["phase"] == phase and r["node"] == n):.3f} s' for n in NODES))
    out = pathlib.Path(args.output) / f'{executor}.json'
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2))
    return 0 if all(isinstance(r['rc'], int) for r in rows) else 1


if __name__ == '__main__':
    sys.exit(main())
