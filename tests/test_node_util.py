"""The nodes' shared lockstep wait (DeferredWait) and start-up wait for readers, in a real rclpy context."""
import time

from builtin_interfaces.msg import Time
import pytest
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from aux_common.node_util import DeferredWait, ParameterError, reader_counts, wait_for_readers


@pytest.fixture(params=['single', 'events'])
def node(request):
    with Context() as ctx:
        n = Node('deferred_wait_test', context=ctx)
        if request.param == 'events':   # AUX_EXECUTOR=events (aux_common.node_util.make_executor)
            from rclpy.experimental import EventsExecutor
            ex = EventsExecutor(context=ctx)
        else:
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


def test_hop_trace_off_wraps_nothing_and_on_records_publish_callback_and_gate(node, monkeypatch, tmp_path):
    from std_msgs.msg import Header
    from aux_common.hop_trace import read_trace
    from aux_common.node_util import install_hop_trace, LockstepGate, QOS_STREAM
    n, ex = node
    got, processed = [], []
    pub = n.create_publisher(Header, 'hop/test', QOS_STREAM)
    sub = n.create_subscription(Header, 'hop/test', got.append, QOS_STREAM)
    n.gate = LockstepGate(n, lambda *item: processed.append(item))
    monkeypatch.delenv('AUX_HOP_TRACE', raising=False)
    assert install_hop_trace(n) is None
    assert 'publish' not in vars(pub) and sub.callback == got.append and 'hold' not in vars(n.gate)
    monkeypatch.setenv('AUX_HOP_TRACE', str(tmp_path))
    buf = install_hop_trace(n)
    spin(ex, 0.3)
    pub.publish(Header(stamp=Time(sec=7, nanosec=5)))
    n.gate.hold(('item', 7_000_000_005), 5.0)
    deadline = time.monotonic() + 5.0
    while not got and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.01)
    n.gate.release()
    assert len(got) == 1 and processed == [('item', 7_000_000_005)]
    buf.write(1)
    records = {(r.kind, r.topic, r.stamp_ns) for r in read_trace(tmp_path)}
    assert records == {('pub', 'hop/test', 7_000_000_005), ('cb', 'hop/test', 7_000_000_005),
                       ('gate', '', 7_000_000_005)}


def test_executor_choice(monkeypatch):
    from aux_common.node_util import executor_choice, ParameterError
    monkeypatch.delenv('AUX_EXECUTOR', raising=False)
    assert executor_choice() == 'events'
    monkeypatch.setenv('AUX_EXECUTOR', 'single')
    assert executor_choice() == 'single'
    monkeypatch.setenv('AUX_EXECUTOR', 'multi')
    with pytest.raises(ParameterError, match="AUX_EXECUTOR='multi': must be events or single"):
        executor_choice()


def test_startup_mark_prints_only_with_the_variable(monkeypatch, capsys):
    from aux_common.node_util import startup_mark
    monkeypatch.delenv('AUX_STARTUP_TRACE', raising=False)
    startup_mark('imported')
    assert capsys.readouterr().err == ''
    monkeypatch.setenv('AUX_STARTUP_TRACE', '1')
    before = time.time()
    startup_mark('matched')
    label, wall_s = capsys.readouterr().err.split()[1:]
    assert label == 'matched' and before - 0.001 <= float(wall_s) <= time.time() + 0.001
