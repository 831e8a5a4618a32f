"""
Start the graph's processes one by one (through `ros2 run`, as run_graph does).

So tests can kill, stop and restart single nodes while a road bag plays.
"""
import argparse
import os
import signal
import subprocess
import time

from aux_bringup.graph import node_commands


def graph_args(**overrides):
    args = {'controller': 'optimal', 'solver': 'nlp', 'predictor': 'oracle', 'horizon_s': 600.0,
            'control_horizon_s': 100.0, 'time_budget_s': 30.0, 'initial_coolant_temp_degc': 85.0, 'initial_soc': 0.55,
            'lockstep_wait_s': 10.0, 'param': []}
    args.update(overrides)
    return argparse.Namespace(**args)


def _without_reader_waits(cmd):
    out, skip = [], False
    for i, arg in enumerate(cmd):
        if skip:
            skip = False
            continue
        if arg == '-p' and i + 1 < len(cmd) and cmd[i + 1].startswith('wait_for_subscribers:='):
            skip = True
            continue
        out.append(arg)
    return out


class Graph:

    def __init__(self, bag, out_dir, args, player_args=None):
        self.out_dir = out_dir
        self.logs = out_dir / 'logs'
        self.logs.mkdir(parents=True, exist_ok=True)
        self.bag_out = out_dir / 'results'
        self.cmds = node_commands(args, bag, self.bag_out)
        if player_args is not None:
            self.cmds['player'] = ['ros2', 'run', 'aux_bringup', 'play', str(bag), *player_args]
            # another player subscribes to other topics: the nodes' reader counts are run_graph's player's
            for name, cmd in self.cmds.items():
                self.cmds[name] = _without_reader_waits(cmd)
        self.procs = {}

    def start(self, *names):
        for name in names:
            log = open(self.logs / f'{name}.log', 'a')
            self.procs[name] = subprocess.Popen(self.cmds[name], stdout=log, stderr=subprocess.STDOUT)

    def node_pids(self, name):
        """The process ids of the node process itself (the child of the ros2 shim)."""
        exe = {'plant': 'lib/aux_plant/plant', 'predictor': 'lib/aux_predictor/predictor',
               'controller': 'lib/aux_controller/controller', 'recorder': 'lib/aux_bringup/record'}[name]
        out = subprocess.run(['pgrep', '-f', exe], capture_output=True, text=True).stdout.split()
        ours = []
        for pid in map(int, out):
            try:
                if os.getppid() and self.procs[name].pid == int(open(f'/proc/{pid}/stat').read().split()[3]):
                    ours.append(pid)
            except (OSError, KeyError):
                pass
        return ours

    def kill(self, name, sig=signal.SIGKILL):
        for pid in self.node_pids(name):
            os.kill(pid, sig)
        self.procs[name].wait(timeout=30)

    def wait(self, name, timeout_s):
        return self.procs[name].wait(timeout=timeout_s)

    def stop_all(self):
        for name in ('player', 'controller', 'predictor', 'plant', 'recorder'):
            proc = self.procs.get(name)
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()

    def log(self, name):
        return (self.logs / f'{name}.log').read_text()


def wait_until(predicate, timeout_s, step_s=0.1):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step_s)
    return predicate()
