"""
CPU time of each process a command starts (doc/plant.md, "CPU per step (issue 17)").

Runs the command and reads /proc/PID/stat of its descendants every --interval-s; prints, per process,
its user + system CPU at the last reading before it stopped (so up to one interval short), the wall
time of the command and the load average at its end.

    nice -n 10 python bench/node_cpu.py -- ros2 run aux_bringup run_graph --bag bags/koblenz_trier \
        --controller rule_based --output results/cpu_rule_based --no-progress
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

TICK_S = 1.0 / os.sysconf('SC_CLK_TCK')


def read_stat(path):
    """(name, ppid, user + system CPU [s]) from a /proc/PID/stat or /proc/PID/task/TID/stat file; None once gone."""
    try:
        with open(path) as f:
            head, tail = f.read().rsplit(')', 1)
        fields = tail.split()
        return head.split('(', 1)[1], int(fields[1]), (int(fields[11]) + int(fields[12])) * TICK_S
    except (OSError, IndexError, ValueError):
        return None


def process_stats() -> dict:
    """read_stat of every process now running, by pid."""
    stats = {}
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            st = read_stat(f'/proc/{entry}/stat')
            if st is not None:
                stats[int(entry)] = st
    return stats


def family(root: int, stats: dict) -> set[int]:
    """The root pid and every descendant of it among ``stats`` (process_stats)."""
    out, grew = {root}, True
    while grew:
        grew = False
        for pid, (_, ppid, _) in stats.items():
            if ppid in out and pid not in out:
                out.add(pid)
                grew = True
    return out


def _name(pid: int) -> str:
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as f:
            args = [a.decode(errors='replace') for a in f.read().split(b'\0') if a]
    except OSError:
        return '?'
    # ros2 run PACKAGE EXECUTABLE ... and python -m MODULE: the executable's name; else the program's
    for i, a in enumerate(args[:-2]):
        if a.endswith('ros2') and args[i + 1] == 'run':
            return args[i + 3] if i + 3 < len(args) else args[-1]
    return ' '.join(os.path.basename(a) for a in args[:3])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--interval-s', type=float, default=0.1, help='time between readings [s]')
    parser.add_argument('command', nargs=argparse.REMAINDER, help='the command, after --')
    args = parser.parse_args(argv)
    command = args.command[1:] if args.command[:1] == ['--'] else args.command
    if not command:
        print('node_cpu: give the command to run after --', file=sys.stderr)
        return 2
    if not args.interval_s > 0:
        print(f'node_cpu: --interval-s must be > 0, got {args.interval_s}', file=sys.stderr)
        return 2
    t0 = time.monotonic()
    proc = subprocess.Popen(command)
    seen: dict[int, list] = {}          # pid -> [name, cpu_s]
    while proc.poll() is None:
        stats = process_stats()
        for pid in family(proc.pid, stats):
            if pid in stats:
                if pid not in seen:
                    seen[pid] = [_name(pid), 0.0]
                seen[pid][1] = stats[pid][2]
        time.sleep(args.interval_s)
    wall = time.monotonic() - t0
    for pid, (name, cpu_s) in sorted(seen.items(), key=lambda kv: -kv[1][1]):
        print(f'node_cpu: {name:40s} pid {pid:7d} CPU {cpu_s:7.2f} s')
    print(f'node_cpu: wall {wall:.2f} s, exit code {proc.returncode}, load at the end {os.getloadavg()}')
    return proc.returncode


if __name__ == '__main__':
    sys.exit(main())
