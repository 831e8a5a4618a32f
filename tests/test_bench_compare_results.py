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


def _bag(path, diagnostics, pump_speed):
    from aux_common.bagio import aux_command, BagWriter, make_header
    with BagWriter(path) as w:
        store = w.store
        w.add_topic('controller/command', 'aux_msgs/msg/AuxCommand')
        w.add_topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')
        for k, u1 in enumerate(pump_speed):
            header = make_header(store, k * 10**9)
            w.write('controller/command', k * 10**9, aux_command(store, header, u1, 0.3, 0.0, 'rule_based'))
        Array = store.types['diagnostic_msgs/msg/DiagnosticArray']
        Status = store.types['diagnostic_msgs/msg/DiagnosticStatus']
        for node in diagnostics:    # two nodes' diagnostics at one log time, in the order given
            w.write('/diagnostics', 5 * 10**9, Array(header=make_header(store, 5 * 10**9), status=[
                Status(level=0, name='x', message='ok', hardware_id=node, values=[])]))


def test_compare_two_bags(tmp_path):
    compare = load('compare_results').compare
    _bag(tmp_path / 'a', ['plant', 'controller'], [0.5, 0.6, 0.7])
    _bag(tmp_path / 'b', ['controller', 'plant'], [0.5, 0.6, 0.7])      # the same, diagnostics in another order
    _bag(tmp_path / 'c', ['plant', 'controller'], [0.5, 0.61, 0.7, 0.8])  # one value differs, one message more
    assert compare(tmp_path / 'a', tmp_path / 'b') == [
        ('/controller/command', 3, 3, 0), ('/diagnostics controller', 1, 1, 0), ('/diagnostics plant', 1, 1, 0)]
    assert compare(tmp_path / 'a', tmp_path / 'c')[0] == ('/controller/command', 3, 4, 2)


def test_cdr_bytes_are_the_stored_bytes_and_the_messages_written_again(tmp_path):
    cdr_bytes = load('compare_results').cdr_bytes
    _bag(tmp_path / 'a', ['plant'], [0.5, 0.6, 0.7])
    _bag(tmp_path / 'c', ['plant'], [0.5, -0.0, 0.7])
    a = cdr_bytes(tmp_path / 'a', 'controller/command')
    assert [t for t, _, _ in a] == [0, 10**9, 2 * 10**9]
    # written by rosbags, so the stored bytes are the bytes rosbags writes again
    assert all(raw == again for _, raw, again in a)
    c = cdr_bytes(tmp_path / 'c', '/controller/command')     # either spelling of the topic
    assert [p[1] == q[1] for p, q in zip(a, c)] == [True, False, True]
    assert cdr_bytes(tmp_path / 'a', 'plant/state') == []
    zero = cdr_bytes(tmp_path / 'c', 'controller/command')[1][1]
    positive_zero = cdr_bytes(tmp_path / 'a', 'controller/command')[0][1]
    assert zero != positive_zero      # -0.0 against 0.5: bytes tell apart what the values do
