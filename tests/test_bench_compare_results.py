"""bench/compare_results.py: value equality of two results bags' messages, by hand-made values."""
import math

import numpy as np

from support.bench_scripts import load


def test_same_values():
    same = load('compare_results').same
    from aux_common.bagio import typestore
    store = typestore()
    Time = store.types['builtin_interfaces/msg/Time']
    Header = store.types['std_msgs/msg/Header']
    a = Header(stamp=Time(sec=1, nanosec=2), frame_id='x')
    assert same(a, Header(stamp=Time(sec=1, nanosec=2), frame_id='x'))
    assert not same(a, Header(stamp=Time(sec=1, nanosec=3), frame_id='x'))     # nested field
    assert not same(a, Header(stamp=Time(sec=1, nanosec=2), frame_id='y'))
    assert same(math.nan, math.nan) and not same(math.nan, 0.0) and not same(1.0, 1.0 + 1e-15)
    assert same(np.array([1.0, math.nan]), np.array([1.0, math.nan]))
    assert not same(np.array([1.0, math.nan]), np.array([1.0, 2.0]))
    assert not same(np.array([1.0, 2.0]), np.array([1.0, 2.0, 3.0]))
    assert same([a, 1], [a, 1]) and not same([a], [a, a])
