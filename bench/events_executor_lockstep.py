"""
Minimal lockstep of two processes, to tell whether rclpy's EventsExecutor stalls on the graph's pattern.

A driver publishes ping k (std_msgs/Header, reliable, KEEP_LAST 10000 as the graph's streams) and
spins its executor with spin_once(timeout_sec=0.01) until the echo's pong k is back, then sends k+1;
the echo answers every ping from its callback and spins with spin_once(timeout_sec=0.1) as the
nodes' main loop does (aux_common.node_util.run). Options add what the graph's nodes add: a one-shot
wall-clock wait re-armed every step (--gate, aux_common.node_util.DeferredWait), and use_sim_time
with a /clock published before every ping (--clock). A step without its pong within 2 s is a stall.

    python bench/events_executor_lockstep.py --driver events --echo events --steps 2000 --gate --clock
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time


def _node(name, use_sim_time):
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    return Node(name, parameter_overrides=[Parameter('use_sim_time', value=use_sim_time)])


def _executor(kind):
    from rclpy.executors import SingleThreadedExecutor
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    return SingleThreadedExecutor()


def echo(args) -> int:
    import rclpy
    from std_msgs.msg import Header
    from aux_common.node_util import DeferredWait, QOS_STREAM
    rclpy.init()
    node = _node('echo', args.clock)
    pub = node.create_publisher(Header, 'lockstep/pong', QOS_STREAM)
    wait = DeferredWait(node, lambda: None) if args.gate else None

    def on_ping(msg):
        if wait is not None:
            wait.arm(5.0)      # as the plant's gate: armed, then disarmed when the input is in
            wait.disarm()
        pub.publish(msg)
    node.create_subscription(Header, 'lockstep/ping', on_ping, QOS_STREAM)
    ex = _executor(args.echo)
    ex.add_node(node)
    end = time.monotonic() + args.timeout_s
    try:
        while rclpy.ok() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.1)
    except Exception:  # noqa: BLE001 - the driver's SIGTERM shuts the context down under the spin
        pass
    return 0


def drive(args) -> int:
    import rclpy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Header
    from aux_common.node_util import ns_to_time, QOS_STREAM
    env = dict(os.environ)
    child = subprocess.Popen([sys.executable, __file__, '--role', 'echo', *sys.argv[1:]], env=env)
    rclpy.init()
    node = _node('driver', args.clock)
    ping = node.create_publisher(Header, 'lockstep/ping', QOS_STREAM)
    clock = node.create_publisher(Clock, '/clock', QOS_STREAM)
    answered = [-1]

    def on_pong(msg):
        answered[0] = max(answered[0], msg.stamp.sec)
    node.create_subscription(Header, 'lockstep/pong', on_pong, QOS_STREAM)
    ex = _executor(args.driver)
    ex.add_node(node)
    try:
        deadline = time.monotonic() + 30.0
        while (ping.get_subscription_count() < 1 or node.count_publishers('lockstep/pong') < 1) \
                and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        t0 = time.monotonic()
        done, stalled_at = 0, None
        for k in range(args.steps):
            if args.clock:
                clock.publish(Clock(clock=ns_to_time(k * 1_000_000_000)))
            ping.publish(Header(stamp=ns_to_time(k * 1_000_000_000)))
            step_deadline = time.monotonic() + 2.0
            while answered[0] < k and time.monotonic() < step_deadline:
                ex.spin_once(timeout_sec=0.01)
            if answered[0] < k:
                stalled_at = k
                break
            done += 1
        wall = time.monotonic() - t0
        print(f'driver {args.driver}, echo {args.echo}, gate {args.gate}, clock {args.clock}: {done} of '
              f'{args.steps} steps in {wall:.2f} s ({1e3 * wall / max(done, 1):.3f} ms per step)'
              + (f'; stalled at step {stalled_at} (no pong within 2 s)' if stalled_at is not None else ''),
              flush=True)
        return 1 if stalled_at is not None else 0
    finally:
        child.terminate()
        child.wait()
        node.destroy_node()
        rclpy.try_shutdown()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--role', choices=['driver', 'echo'], default='driver')
    parser.add_argument('--driver', choices=['single', 'events'], default='events')
    parser.add_argument('--echo', choices=['single', 'events'], default='events')
    parser.add_argument('--steps', type=int, default=2000)
    parser.add_argument('--gate', action='store_true', help='re-arm a one-shot wall-clock wait every step')
    parser.add_argument('--clock', action='store_true', help='use_sim_time and a /clock before every ping')
    parser.add_argument('--timeout-s', type=float, default=300.0, help='the echo ends after this long [s]')
    args = parser.parse_args(argv)
    return echo(args) if args.role == 'echo' else drive(args)


if __name__ == '__main__':
    sys.exit(main())
