"""
The recorder node's close() in a real rclpy context (aux_bringup.record_node.Recorder, in-process).

With a flush interval far longer than the run no periodic flush ever writes: every message in the bag got there
through close(). The process tests (test_record_play.py) cover the same through `ros2 run` and signals.
"""
import time

import pytest
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import NavSatFix

from aux_bringup.record_node import Recorder
from aux_common.node_util import QOS_STREAM

N = 40


def spin_until(ex, done, timeout_s=20.0):
    end = time.monotonic() + timeout_s
    while not done() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.01)
    return done()


@pytest.fixture
def graph():
    with Context() as ctx:
        ex = SingleThreadedExecutor(context=ctx)
        nodes = []

        def add(node):
            nodes.append(node)
            ex.add_node(node)
            return node
        yield ctx, ex, add
        ex.shutdown()
        for node in nodes:
            node.destroy_node()


def fix(k):
    msg = NavSatFix()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 100 + k, 5000 * k
    msg.latitude, msg.longitude, msg.altitude = 50.0 + 1e-4 * k, 7.0 - 1e-4 * k, float(k)
    return msg


def test_close_writes_every_message_received_when_no_flush_came(graph, tmp_path, capsys):
    ctx, ex, add = graph
    out = tmp_path / 'rec'
    rec = add(Recorder(str(out), ['gps/fix'], flush_interval_s=1e6, overwrite=False, context=ctx))
    assert rec.get_name() == 'recorder'   # the name the graph's tools and parameter files address
    peer = add(Node('recorder_close_peer', context=ctx))
    pub = peer.create_publisher(NavSatFix, 'gps/fix', QOS_STREAM)
    assert spin_until(ex, lambda: pub.get_subscription_count() > 0), 'the recorder never subscribed'
    for k in range(N // 2):
        pub.publish(fix(k))
    assert spin_until(ex, lambda: rec.writer.counts['/gps/fix'] == N // 2), rec.writer.counts
    spin_until(ex, lambda: False, timeout_s=1.2)   # longer than the writer's default interval (1 s): not this one's
    for k in range(N // 2, N):
        pub.publish(fix(k))
    assert spin_until(ex, lambda: rec.writer.counts['/gps/fix'] == N), rec.writer.counts
    assert not list(out.glob('*.mcap')), 'a segment was written before close(): the test would not test close()'
    rec.close()
    assert f'[record] {N} messages in {out}: /gps/fix={N}\n' in capsys.readouterr().out
    with Reader(out) as reader:
        got = [(t, bytes(raw)) for _, t, raw in reader.messages()]
        assert [c.topic for c in reader.connections] == ['/gps/fix']
    assert [t for t, _ in got] == [(100 + k) * 1_000_000_000 + 5000 * k for k in range(N)]   # header stamps
    from rclpy.serialization import deserialize_message
    lat = [deserialize_message(raw, NavSatFix).latitude for _, raw in got]
    assert lat == [50.0 + 1e-4 * k for k in range(N)]


def test_overwrite_progress_and_a_topic_found_by_discovery(graph, tmp_path):
    """
    An existing bag is replaced with overwrite; a topic outside the graph table is found by discovery.

    Its messages carry no header, so their log time is the recorder's clock at reception (not bytes of the payload
    read as a stamp); every vehicle state written is announced on recorder/progress with its stamp.
    """
    from aux_msgs.msg import VehicleState
    from std_msgs.msg import Header, String
    ctx, ex, add = graph
    out = tmp_path / 'rec'
    out.mkdir()
    (out / 'old.txt').write_text('an earlier run')
    peer = add(Node('recorder_discovery_peer', context=ctx))
    chatter = peer.create_publisher(String, 'chatter', QOS_STREAM)
    states = peer.create_publisher(VehicleState, 'vehicle/state', QOS_STREAM)
    progress = []
    peer.create_subscription(Header, 'recorder/progress', lambda m: progress.append(m.stamp.sec), QOS_STREAM)
    t_before = time.time_ns()
    rec = add(Recorder(str(out), ['vehicle/state', 'chatter'], flush_interval_s=1e6, overwrite=True, context=ctx))
    assert not (out / 'old.txt').exists()
    assert spin_until(ex, lambda: chatter.get_subscription_count() > 0 and states.get_subscription_count() > 0
                      and peer.count_publishers('recorder/progress') > 0), 'the recorder never subscribed'
    for k in range(5):
        chatter.publish(String(data=f'\x01\x01 message {k}'))   # bytes that would read as a stamp if taken as one
        msg = VehicleState()
        msg.header.stamp.sec = 1000 + k
        states.publish(msg)
    assert spin_until(ex, lambda: len(progress) == 5 and rec.writer.counts.get('/chatter') == 5), \
        (progress, rec.writer.counts)
    rec.close()
    t_after = time.time_ns()
    assert progress == [1000 + k for k in range(5)]
    with Reader(out) as reader:
        times = {}
        for conn, t, _ in reader.messages():
            times.setdefault(conn.topic, []).append(t)
    assert times['/vehicle/state'] == [(1000 + k) * 1_000_000_000 for k in range(5)]
    assert len(times['/chatter']) == 5 and all(t_before <= t <= t_after for t in times['/chatter']), times


def test_the_periodic_flush_writes_while_no_message_comes(graph, tmp_path):
    """
    A flush interval of 2 s: what came before a quiet spell is on disk 2 s later, before any close().

    The writer also flushes when a message arrives after the interval; only the recorder's own timer flushes
    while nothing arrives (what a SIGKILL in a quiet spell would otherwise lose). The interval is long against the
    three messages' delivery, so the writer's own flush cannot put all three on disk (seen at 0.2 s on a loaded
    machine).
    """
    ctx, ex, add = graph
    out = tmp_path / 'rec'
    # on sim time with no /clock the node's clock stands still: the flushes go by the steady wall clock
    from rclpy.parameter import Parameter
    rec = add(Recorder(str(out), ['gps/fix'], flush_interval_s=2.0, overwrite=False, context=ctx,
                       parameter_overrides=[Parameter('use_sim_time', value=True)]))
    peer = add(Node('recorder_flush_peer', context=ctx))
    pub = peer.create_publisher(NavSatFix, 'gps/fix', QOS_STREAM)
    assert spin_until(ex, lambda: pub.get_subscription_count() > 0), 'the recorder never subscribed'
    for k in range(3):
        pub.publish(fix(k))
    assert spin_until(ex, lambda: rec.writer.counts['/gps/fix'] == 3), rec.writer.counts
    assert spin_until(ex, lambda: on_disk(out) == 3, timeout_s=5.0), f'{on_disk(out)} of 3 messages on disk after 5 s'
    with Reader(out) as reader:   # readable as it is, without close()
        assert len(list(reader.messages())) == 3
    rec.close()


def on_disk(bag):
    """Messages in the closed segments the bag's metadata.yaml lists."""
    import yaml
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return meta['message_count']


def test_a_latched_topic_published_before_the_recorder_started_is_recorded(graph, tmp_path):
    """The route profile is latched: a recorder started after it was published still gets it."""
    from aux_common.node_util import QOS_LATCHED
    from aux_msgs.msg import RouteProfile
    ctx, ex, add = graph
    peer = add(Node('recorder_latched_peer', context=ctx))
    pub = peer.create_publisher(RouteProfile, 'route/profile', QOS_LATCHED)
    msg = RouteProfile()
    msg.header.stamp.sec = 7
    pub.publish(msg)
    out = tmp_path / 'rec'
    rec = add(Recorder(str(out), ['route/profile'], flush_interval_s=1e6, overwrite=False, context=ctx))
    spin_until(ex, lambda: rec.writer.counts['/route/profile'] == 1, timeout_s=5.0)
    rec.close()
    with Reader(out) as reader:
        assert [t for _, t, _ in reader.messages()] == [7 * 1_000_000_000]
