"""The nodes' shared lockstep wait (DeferredWait) and start-up wait for readers, in a real rclpy context."""
import time

import pytest
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from aux_common.node_util import DeferredWait, ParameterError, reader_counts, wait_for_readers


@pytest.fixture
def node():
    with Context() as ctx:
        n = Node('deferred_wait_test', context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(n)
        yield n, ex
        ex.shutdown()
        n.destroy_node()


def spin(ex, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.01)


def test_fires_once_per_arm_and_not_after_disarm(node):
    n, ex = node
    fired = []
    wait = DeferredWait(n, lambda: fired.append(time.monotonic()))
    spin(ex, 0.2)
    assert fired == [], 'an unarmed wait must not fire'
    t0 = time.monotonic()
    wait.arm(0.05)
    spin(ex, 0.5)
    assert len(fired) == 1 and fired[0] - t0 >= 0.045, fired      # one-shot, not before its period
    assert not wait.armed
    wait.arm(0.05)
    wait.disarm()                                                  # the awaited message came in time
    spin(ex, 0.3)
    assert len(fired) == 1
    wait.arm(0.15)                                                 # a new period (the parameter changed)
    t1 = time.monotonic()
    spin(ex, 0.6)
    assert len(fired) == 2 and fired[1] - t1 >= 0.14, fired


def test_reader_counts_parse_topic_count_entries_and_name_a_bad_one():
    assert reader_counts(['none'], 'w') == {} and reader_counts([], 'w') == {}
    assert reader_counts(['plant/state=3', '/diagnostics=1'], 'w') == {'plant/state': 3, '/diagnostics': 1}
    for bad in ('plant/state', 'plant/state=0', 'plant/state=x', '=2'):
        with pytest.raises(ParameterError, match=f"w: '{bad}' is not TOPIC=COUNT"):
            reader_counts([bad], 'w')


def test_wait_for_readers_returns_once_matched_and_names_what_is_short(node):
    from std_msgs.msg import Header
    n, _ = node
    pub = n.create_publisher(Header, 'wait_test', 10)
    other = Node('wait_reader', context=n.context)
    other.create_subscription(Header, 'wait_test', lambda m: None, 10)
    try:
        t0 = time.monotonic()
        assert wait_for_readers(n, {'wait_test': 1}, 10.0) == {}   # matched (within the 10 s)
        assert pub.get_subscription_count() == 1 and time.monotonic() - t0 < 10.0
        t0 = time.monotonic()
        assert wait_for_readers(n, {'wait_test': 2}, 0.3) == {'wait_test': (1, 2)}
        assert time.monotonic() - t0 >= 0.3
        assert wait_for_readers(n, {'wait_test': 2}, 5.0, stop=lambda: True) == {'wait_test': (1, 2)}   # Ctrl-C
        with pytest.raises(ParameterError, match='names not_mine, which the node does not publish'):
            wait_for_readers(n, {'not_mine': 1}, 1.0)
    finally:
        other.destroy_node()
