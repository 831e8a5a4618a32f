"""
`ros2 run aux_bringup record --output DIR [--topics ...]`: record graph topics to a rosbag2 MCAP bag.

Raw CDR bytes are written as received, with the message definitions. The bag is written in closed
segments every flush interval (default 1 s wall time; see aux_common.bagio.SegmentedBagWriter), so
Ctrl-C or SIGTERM leaves a complete bag and SIGKILL loses at most one flush interval. Log time is
the message's header stamp (sim time), so the bag is ordered like the graph's time.
"""
import sys

import rclpy
from rclpy.node import Node

from aux_common import bagio
from aux_common.node_util import (GRAPH_TOPICS, msg_class, QOS_LATCHED, QOS_PREDICTION, QOS_STREAM, run, stamp_from_cdr,
                                  STAMPED_TYPES)

DEFAULT_TOPICS = [t for t in GRAPH_TOPICS if t != '/clock']


class Recorder(Node):

    def __init__(self, output: str, topics: list[str], flush_interval_s: float, overwrite: bool,
                 progress_period_s: float = 0.0, **kwargs):
        super().__init__('recorder', **kwargs)
        self.writer = bagio.SegmentedBagWriter(output, flush_interval_s=flush_interval_s, overwrite=overwrite)
        self._subs = []
        self._pending = []
        for topic in topics:
            if topic in GRAPH_TOPICS:
                self._subscribe(topic, GRAPH_TOPICS[topic][0], GRAPH_TOPICS[topic][1])
            else:
                self._pending.append(topic)
        if self._pending:
            self._discovery = self.create_timer(0.5, self._discover)
        # Wall-clock flushes: on the node's clock (sim time with use_sim_time) a lockstep run would
        # flush every step.
        from rclpy.clock import Clock, ClockType
        self._flusher = self.create_timer(flush_interval_s, self.writer.flush,
                                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        # Lockstep progress: the stamp of the last vehicle state written (the player can wait for it), once
        # every progress_period_s of the states' time (0: every state; doc/architecture.md, "Where the cores go").
        from std_msgs.msg import Header
        self._Header = Header
        self._progress_period_ns = int(round(progress_period_s * 1e9))
        self._last_progress_ns = None
        self.progress_pub = self.create_publisher(Header, 'recorder/progress', QOS_STREAM)
        self.get_logger().info(f'recording {len(topics)} topics into {output}')

    def _subscribe(self, topic, msgtype, latched):
        resolved = self.resolve_topic_name(topic)
        self.writer.add_topic(resolved, msgtype, latched=latched)
        stamped = msgtype in STAMPED_TYPES

        def on_raw(raw, _topic=resolved, _stamped=stamped):
            t_ns = stamp_from_cdr(raw) if _stamped else None
            if t_ns is None:
                t_ns = self.get_clock().now().nanoseconds
            self.writer.write_raw(_topic, t_ns, raw)
            if _topic == '/vehicle/state' and (self._last_progress_ns is None
                                               or t_ns - self._last_progress_ns >= self._progress_period_ns):
                self._last_progress_ns = t_ns
                self.progress_pub.publish(self._Header(stamp=rclpy.time.Time(nanoseconds=t_ns).to_msg()))

        qos = QOS_LATCHED if latched else QOS_PREDICTION if msgtype == 'aux_msgs/msg/Prediction' else QOS_STREAM
        self._subs.append(self.create_subscription(msg_class(msgtype), topic, on_raw, qos, raw=True))

    def _discover(self):
        known = dict(self.get_topic_names_and_types())
        for topic in list(self._pending):
            resolved = self.resolve_topic_name(topic)
            if resolved in known:
                self._subscribe(topic, known[resolved][0], False)
                self._pending.remove(topic)

    def close(self):
        self.writer.close()
        total = sum(self.writer.counts.values())
        counts = ', '.join(f'{t}={n}' for t, n in self.writer.counts.items())
        print(f'[record] {total} messages in {self.writer.path}: {counts}', flush=True)


def main(argv=None):
    argv = rclpy.utilities.remove_ros_args(sys.argv if argv is None else argv)[1:]
    from aux_common.cli import parser as cli_parser
    parser = cli_parser('aux_bringup', 'record', __doc__)
    parser.add_argument('--output', required=True, help='bag directory to create')
    parser.add_argument('--topics', nargs='+', default=DEFAULT_TOPICS,
                        help='topics to record (default: the graph topics)')
    parser.add_argument('--flush-interval-s', type=float, default=1.0,
                        help='wall time between flushes; the most a SIGKILL can lose [s] (default 1.0)')
    parser.add_argument('--overwrite', action='store_true', help='replace an existing output bag')
    parser.add_argument('--progress-period-s', type=float, default=0.0,
                        help='publish recorder/progress once per this much time of the vehicle states [s] '
                             '(default 0: after every vehicle state)')
    args = parser.parse_args(argv)
    if not args.flush_interval_s > 0:
        parser.error(f'--flush-interval-s must be > 0, got {args.flush_interval_s}')
    if not 0.0 <= args.progress_period_s < float('inf'):
        parser.error(f'--progress-period-s must be a finite number >= 0, got {args.progress_period_s}')
    try:
        return run(lambda: Recorder(args.output, args.topics, args.flush_interval_s, args.overwrite,
                                    args.progress_period_s))
    except bagio.BagError as exc:
        print(f'record: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
