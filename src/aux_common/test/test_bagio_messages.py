"""The bag helpers' messages and checks built by hand: the command with and without its plan, headers, NaN checks."""
import math

import numpy as np
import pytest

from aux_common.bagio import aux_command, BagError, check_finite_columns, make_header, stamp_ns, typestore


def test_a_command_carries_its_plan_column_by_column_and_none_without_one():
    store = typestore()
    header = make_header(store, 12_500_000_000, 'truck')
    plan = (2.0, [(0.1, 0.2, 300.0), (0.4, 0.5, 600.0), (0.7, 0.8, 900.0)])
    msg = aux_command(store, header, 0.3, 0.6, 1500.0, 'mpc', plan)
    assert (msg.pump_speed, msg.fan_speed, msg.generator_power, msg.mode) == (0.3, 0.6, 1500.0, 'mpc')
    assert msg.plan_step_s == 2.0
    np.testing.assert_array_equal(msg.plan_pump_speed, [0.1, 0.4, 0.7])
    np.testing.assert_array_equal(msg.plan_fan_speed, [0.2, 0.5, 0.8])
    np.testing.assert_array_equal(msg.plan_generator_power, [300.0, 600.0, 900.0])
    assert msg.plan_pump_speed.dtype == np.float64
    bare = aux_command(store, header, 0.3, 0.6, 1500.0, 'fallback')
    assert bare.plan_step_s == 0.0
    for name in ('plan_pump_speed', 'plan_fan_speed', 'plan_generator_power'):
        assert len(getattr(bare, name)) == 0, name
    assert stamp_ns(msg) == 12_500_000_000 and msg.header.frame_id == 'truck'
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 500_000_000)


def test_the_finite_check_names_the_first_bad_value_and_lets_nan_through_only_where_allowed():
    check_finite_columns('b.mcap', '/t', {'a': [1.0, 2.0], 'b': [math.nan, 0.0]}, allow_nan=('b',))
    with pytest.raises(BagError, match=r'^b.mcap: /t message 1: a is nan \(NaN or infinite\)$'):
        check_finite_columns('b.mcap', '/t', {'a': [1, math.nan, math.inf]})
    with pytest.raises(BagError, match=r'^b.mcap: /t message 0: b is inf'):
        check_finite_columns('b.mcap', '/t', {'b': [math.inf, math.nan]}, allow_nan=('b',))
    with pytest.raises(BagError, match='message 2: c is -inf'):
        check_finite_columns('b.mcap', '/t', {'c': [1, 2, -math.inf]})    # integers first: read as floats


def test_topics_asked_for_that_the_bag_does_not_hold_give_no_messages(tmp_path):
    """Not every message of the bag (rosbags reads all connections when given none), and no KeyError."""
    from aux_common.bagio import BagWriter, read_messages
    store = typestore()
    clock = store.types['rosgraph_msgs/msg/Clock'](clock=store.types['builtin_interfaces/msg/Time'](sec=1, nanosec=0))
    with BagWriter(tmp_path / 'bag') as w:
        w.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        w.write('/clock', 5, clock)
    assert list(read_messages(tmp_path / 'bag', ['vehicle/state', 'clock'])) == []
    assert [t for t, _, _ in read_messages(tmp_path / 'bag', ['/clock'])] == ['/clock']
