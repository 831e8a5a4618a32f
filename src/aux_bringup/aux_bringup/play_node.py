"""
`ros2 run aux_bringup play BAG [--rate R | --lockstep] [--topics ...]`: play a road bag into the graph.

Publishes the recorded CDR bytes without re-encoding, and /clock before each time step so nodes
with use_sim_time follow the bag's time. Modes: real time (default), `--rate R` (R times real
time), or `--lockstep`: as fast as the graph can go, each step waiting until every topic in
`--answer-topics` (default plant/state) has answered with a stamp at or past the step's time.
"""
import sys
import time

import rclpy
from rclpy.node import Node

from aux_common import bagio
from aux_common.node_util import GRAPH_TOPICS, msg_class, QOS_LATCHED, QOS_STREAM, stamp_from_cdr, startup_mark
from aux_common.topics import relative

# Types of the topics a lockstep step can wait for: the graph's, and the progress headers of the
# predictor and the recorder (not recorded, so not in GRAPH_TOPICS).
ANSWER_TYPES = {topic: msgtype for topic, (msgtype, _) in GRAPH_TOPICS.items()} | {
    'recorder/progress': 'std_msgs/msg/Header', 'predictor/progress': 'std_msgs/msg/Header'}


class PlayError(ValueError):
    """A bag the player cannot play; the message names the bag and the problem."""


# Road-bag streams whose header stamps must strictly increase (they drive the graph's time).
STREAM_TOPICS = ('vehicle/state', 'vehicle/external_variables', 'gps/fix')


def load_steps(path, topics=None):
    """
    Read a bag into time steps: list of (t_ns, [(topic, raw), ...]) and the topic -> (type, latched) map.

    Refused with a PlayError naming the bag: no metadata.yaml, an unreadable (e.g. truncated) bag, a
    graph topic with the wrong type, no vehicle/state when all topics are played, asked-for topics
    missing, or header stamps that do not increase on a road-bag stream (``STREAM_TOPICS``).
    """
    from rosbags.rosbag2 import Reader
    import pathlib
    path = pathlib.Path(path)
    if not (path / 'metadata.yaml').is_file():
        raise PlayError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    try:
        with Reader(path) as reader:
            # old bags store relative names ('vehicle/state'), new ones fully qualified: match either way
            wanted = None if topics is None else {relative(t) for t in topics}
            conns = [c for c in reader.connections if wanted is None or relative(c.topic) in wanted]
            try:
                bagio.check_topic_types(path, conns)
            except bagio.BagError as exc:
                raise PlayError(str(exc)) from None
            if topics is not None:
                missing = sorted(t for t in topics if relative(t) not in {relative(c.topic) for c in conns})
                if missing:
                    raise PlayError(f'{path}: topic(s) not in the bag: {", ".join(missing)}')
            elif not any(c.topic.lstrip('/') == 'vehicle/state' for c in conns):
                raise PlayError(f'{path}: no vehicle/state topic (is this a road bag?)')
            types = {}
            for c in conns:
                latched = any(getattr(q, 'durability', None) is not None and q.durability.name == 'TRANSIENT_LOCAL'
                              for q in (c.ext.offered_qos_profiles or []))
                types[relative(c.topic)] = (c.msgtype, latched)   # published by the graph name (a namespace applies)
            steps = []
            last_stamp, count = {}, {}
            for conn, timestamp, raw in reader.messages(connections=conns):
                raw = bytes(raw)
                name = conn.topic.lstrip('/')
                if name in STREAM_TOPICS:
                    stamp = stamp_from_cdr(raw)
                    count[name] = count.get(name, 0) + 1
                    if stamp is not None and name in last_stamp and stamp <= last_stamp[name]:
                        raise PlayError(f'{path}: {name} header stamps do not increase (message {count[name] - 1}: '
                                        f'{stamp / 1e9:.9f} s after {last_stamp[name] / 1e9:.9f} s)')
                    last_stamp[name] = stamp
                if steps and steps[-1][0] == timestamp:
                    steps[-1][1].append((relative(conn.topic), raw))
                else:
                    steps.append((timestamp, [(relative(conn.topic), raw)]))
    except PlayError:
        raise
    except Exception as exc:  # noqa: BLE001 - name the bag, not rosbags' internals
        raise PlayError(f'{path}: cannot read bag: {exc}') from None
    if not steps:
        raise PlayError(f'{path}: the bag holds no messages on the selected topics')
    return steps, types


def wait_counts(wait_topics, wait_count: int) -> dict[str, int]:
    """
    The subscribers to wait for per topic of --wait-topics, {topic: count}.

    TOPIC=COUNT names its own count, a bare topic takes wait_count (0: not waited for). A malformed entry
    is a ParameterError.
    """
    from aux_common.node_util import reader_counts
    wanted = reader_counts([t for t in wait_topics if '=' in t], '--wait-topics')
    wanted.update({t: wait_count for t in wait_topics if '=' not in t and wait_count > 0})
    return wanted


class Player(Node):
    def __init__(self, steps, types, rate, lockstep, answer_topics, wait: dict[str, int], wait_timeout_s,
                 answer_timeout_s, lagging_topics=(), max_lag_steps=0, lagging_period_s=0.0, **kwargs):
        super().__init__('player', **kwargs)
        from rosgraph_msgs.msg import Clock
        self._Clock = Clock
        self.steps, self.rate, self.lockstep = steps, rate, lockstep
        self.answer_timeout_s = answer_timeout_s
        self.clock_pub = self.create_publisher(Clock, '/clock', QOS_STREAM)
        self.pubs = {}
        for topic, (msgtype, latched) in types.items():
            if topic == '/clock':
                continue
            self.pubs[topic] = self.create_publisher(msg_class(msgtype), topic, QOS_LATCHED if latched else QOS_STREAM)
        self.answered = {}
        # Topics off the critical path (the recorder, the predictor between the controller's solves) may
        # answer up to max_lag_steps behind; their queues (depth 10000) hold the difference.
        self.lag = {t: int(max_lag_steps) for t in lagging_topics}
        # They may answer only once per lagging_period_s of the bag's time: at the end they are waited for up
        # to the last step less that.
        self.lagging_period_ns = int(round(lagging_period_s * 1e9))
        self._subs = []
        if lockstep:
            for topic in list(answer_topics) + [t for t in lagging_topics if t not in answer_topics]:
                self.answered[topic] = -1
                cls = msg_class(ANSWER_TYPES.get(topic, 'aux_msgs/msg/PlantState'))
                self._subs.append(self.create_subscription(cls, topic, self._make_answer(topic), QOS_STREAM, raw=True))
        self.wait, self.wait_timeout_s = wait, wait_timeout_s   # {topic: subscribers} (wait_counts)
        self.published = dict.fromkeys(self.pubs, 0)
        self.late_answers = 0
        self.hop_trace = None     # aux_common.hop_trace.TraceBuffer with AUX_HOP_TRACE (main)

    def _make_answer(self, topic):
        def on_raw(raw):
            t = stamp_from_cdr(raw)
            if t is not None and t > self.answered[topic]:
                self.answered[topic] = t
        return on_raw

    def spin_for(self, executor, seconds):
        end = time.monotonic() + seconds
        while True:
            executor.spin_once(timeout_sec=max(0.0, min(0.01, end - time.monotonic())))
            if time.monotonic() >= end:
                return

    def wait_for_graph(self, executor):
        deadline = time.monotonic() + self.wait_timeout_s
        pubs = [(self.pubs[t], n) for t, n in self.wait.items() if t in self.pubs]
        while any(p.get_subscription_count() < n for p, n in pubs):
            if time.monotonic() > deadline:
                return False
            executor.spin_once(timeout_sec=0.05)
        startup_mark('matched')
        if self.lockstep:
            for topic in self.answered:
                while self.count_publishers(topic) < 1:
                    if time.monotonic() > deadline:
                        return False
                    executor.spin_once(timeout_sec=0.05)
        self.spin_for(executor, 0.2)
        return True

    def play(self, executor, progress=None):
        t0 = self.steps[0][0]
        wall0 = time.monotonic()
        trace = self.hop_trace
        for i, (t_ns, items) in enumerate(self.steps):
            if trace is not None:
                t_step = trace.clock()
            if not self.lockstep and self.rate > 0:
                target = wall0 + (t_ns - t0) / 1e9 / self.rate
                while time.monotonic() < target:
                    executor.spin_once(timeout_sec=min(0.05, max(0.0, target - time.monotonic())))
            # /clock first, so nodes with use_sim_time see the step's time before its messages; the
            # vehicle state next, since the plant's answer is on the critical path of a lockstep step.
            self.clock_pub.publish(self._Clock(clock=rclpy.time.Time(nanoseconds=t_ns).to_msg()))
            for topic, raw in sorted(items, key=lambda item: item[0] != 'vehicle/state'):
                if topic in self.pubs:
                    self.pubs[topic].publish(raw)
                    self.published[topic] += 1
            if self.lockstep:
                self._await(executor, {k: self.steps[max(i - self.lag.get(k, 0), 0)][0] for k in self.answered})
            else:
                executor.spin_once(timeout_sec=0.0)
            if trace is not None:
                trace.add('step', '', t_ns, t_step, trace.clock())
            if progress is not None:
                progress(i + 1, len(self.steps), t_ns - t0)
        if self.lockstep and self.lag:   # the lagging topics catch up with the last step (less their period)
            last = self.steps[-1][0]
            self._await(executor, {k: last - (self.lagging_period_ns if k in self.lag else 0) for k in self.answered},
                        10.0 * self.answer_timeout_s)
        self.spin_for(executor, 0.2)

    def _await(self, executor, due_ns: dict, timeout_s: float | None = None):
        """Spin until every answer topic has answered at or past its due stamp, or the timeout."""
        wait_s = self.answer_timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + wait_s
        while any(self.answered[k] < t for k, t in due_ns.items()):
            if time.monotonic() > deadline:
                self.late_answers += 1
                late = [k for k, t in due_ns.items() if self.answered[k] < t]
                self.get_logger().warning(
                    f'lockstep: no answer on {late} for t={max(due_ns.values()) / 1e9:.1f} s within '
                    f'{wait_s:.1f} s; going on',
                    throttle_duration_sec=5.0)
                return
            executor.spin_once(timeout_sec=0.01)


def main(argv=None):
    argv = rclpy.utilities.remove_ros_args(sys.argv if argv is None else argv)[1:]
    from aux_common.cli import parser as cli_parser
    parser = cli_parser('aux_bringup', 'play', __doc__)
    parser.add_argument('bag', help='road bag directory')
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument('--rate', type=float, default=1.0, help='playback rate over real time (default 1.0)')
    mode.add_argument('--lockstep', action='store_true', help='as fast as the graph answers, step by step')
    parser.add_argument('--topics', nargs='+', help='play only these topics')
    parser.add_argument('--answer-topics', nargs='+', default=['plant/state'],
                        help='lockstep: topics that must answer each step (default plant/state)')
    parser.add_argument('--wait-topics', nargs='+', default=['vehicle/state'],
                        help='wait for subscribers on these topics first (default vehicle/state); TOPIC=COUNT '
                             'waits for COUNT on that topic, a bare TOPIC for --wait-subscribers')
    parser.add_argument('--wait-subscribers', type=int, default=0,
                        help='subscribers to wait for on each --wait-topics topic before playing '
                             '(default 0: do not wait)')
    parser.add_argument('--wait-timeout-s', type=float, default=60.0, help='give up waiting after this long [s]')
    parser.add_argument('--answer-timeout-s', type=float, default=5.0, help='lockstep: wait this long per step [s]')
    parser.add_argument('--lagging-topics', nargs='+', default=[],
                        help='lockstep: answer topics that may lag behind by up to --max-lag-steps '
                             '(e.g. recorder/progress)')
    parser.add_argument('--max-lag-steps', type=int, default=200,
                        help='lockstep: how many steps the --lagging-topics may fall behind (default 200)')
    parser.add_argument('--lagging-period-s', type=float, default=0.0,
                        help='lockstep: the --lagging-topics answer at least once per this much bag time; the '
                             'last step waits for them up to its stamp less this [s] (default 0)')
    parser.add_argument('--progress', action='store_true', help='print progress lines')
    args = parser.parse_args(argv)
    if not args.lockstep and not args.rate > 0:
        parser.error(f'--rate must be > 0, got {args.rate}')
    if not 0.0 <= args.lagging_period_s < float('inf'):
        parser.error(f'--lagging-period-s must be a finite number >= 0, got {args.lagging_period_s}')
    from aux_common.node_util import executor_choice, install_hop_trace, make_executor, ParameterError
    startup_mark('imported')
    try:
        wait = wait_counts(args.wait_topics, args.wait_subscribers)
    except ParameterError as exc:
        parser.error(str(exc))
    try:
        steps, types = load_steps(args.bag, args.topics)
        startup_mark('loaded')
    except PlayError as exc:
        print(f'play: {exc}', file=sys.stderr)
        return 2
    try:
        executor_choice()
    except ParameterError as exc:
        print(f'play: {exc}', file=sys.stderr)
        return 2
    rclpy.init()
    node = None
    rc = 0
    try:
        node = Player(steps, types, args.rate, args.lockstep, args.answer_topics, wait, args.wait_timeout_s,
                      args.answer_timeout_s, args.lagging_topics, max(args.max_lag_steps, 0), args.lagging_period_s)
        startup_mark('constructed')
        node.hop_trace = install_hop_trace(node)
        executor = make_executor()
        executor.add_node(node)
        if not node.wait_for_graph(executor):
            print(f'play: the subscribers on {" ".join(args.wait_topics)} (--wait-subscribers '
                  f'{args.wait_subscribers} for a bare topic) or the publishers of the answer topics did not all '
                  f'appear within {args.wait_timeout_s} s', file=sys.stderr)
            return 3
        last = [0.0]

        def progress(i, n, dt_ns):
            if args.progress and (time.monotonic() - last[0] > 1.0 or i == n):
                last[0] = time.monotonic()
                print(f'[play] {i}/{n} steps, t={dt_ns / 1e9:.0f} s', flush=True)

        node.play(executor, progress)
        total = sum(node.published.values())
        print(f'[play] published {total} messages in {len(steps)} steps'
              + (f', {node.late_answers} late answers' if args.lockstep else ''), flush=True)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        rc = 130
    finally:
        if node is not None:
            node.destroy_node()
            if node.hop_trace is not None:
                import os
                node.hop_trace.write(os.getpid())
        rclpy.try_shutdown()
    return rc


if __name__ == '__main__':
    sys.exit(main())
