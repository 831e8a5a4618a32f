"""
The bag writers and the bag metadata helpers of aux_common.bagio, without a ROS graph (fast).

SegmentedBagWriter: the segments it flushes, the metadata it keeps while running, the one zstd file a clean close
leaves (consolidated, the segments gone) or the segments kept; BagWriter's overwrite rule and raw writes; the
custom_data map; the offered QoS per topic; the topic-type check; the .msg directory without the ament index.
"""
from __future__ import annotations

import json

from mcap.reader import make_reader
import pytest
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader
import yaml

from aux_common import bagio

STORE = bagio.typestore()
TIME = STORE.types['builtin_interfaces/msg/Time']
CLOCK = STORE.types['rosgraph_msgs/msg/Clock']


def clock_cdr(k: int) -> bytes:
    return bytes(STORE.serialize_cdr(CLOCK(clock=TIME(sec=k, nanosec=7 * k)), 'rosgraph_msgs/msg/Clock'))


class FakeClock:
    """A monotonic clock the test moves by hand (the writer's flush timer)."""

    def __init__(self):
        self.t = 100.0

    def monotonic(self):
        return self.t


def meta(path):
    return yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def messages(path):
    with Reader(path) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


def chunk_compressions(mcap_path):
    with open(mcap_path, 'rb') as f:
        return {c.compression for c in make_reader(f).get_summary().chunk_indexes}


def written(path, flushes, consolidate=True, interval_s=1e6, stale=False):
    """Five /clock messages (raw) and two texts (serialised here), flush() after the message indices given."""
    w = bagio.SegmentedBagWriter(path, flush_interval_s=interval_s)
    if stale:   # the temporary of a consolidation that was killed: replaced by the next
        (path / '.consolidated').mkdir()
        (path / '.consolidated' / 'junk.mcap').write_text('x')
    w.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    w.add_topic('gps/fix', 'sensor_msgs/msg/NavSatFix')   # never written: not in the bag
    w.add_topic('test/text', 'std_msgs/msg/String')
    sent = []
    for k in range(5):
        sent.append(('/clock', 1_000 * (k + 1), clock_cdr(k)))
        w.write_raw('clock', 1_000 * (k + 1), clock_cdr(k))
        if k in (1, 3):
            msg = STORE.types['std_msgs/msg/String'](data=f'text {k}')
            w.write('/test/text', 1_000 * (k + 1) + 1, msg)
            sent.append(('/test/text', 1_000 * (k + 1) + 1, bytes(STORE.serialize_cdr(msg, 'std_msgs/msg/String'))))
        if k in flushes:
            w.flush()
    w.close(consolidate=consolidate)
    return w, sent


@pytest.mark.parametrize('flushes', [(2,), (0, 2)])
def test_a_clean_close_merges_the_segments_into_one_zstd_file(tmp_path, flushes):
    """Two or three segments (flushes after the messages given, and the close) become one file."""
    path = tmp_path / 'run'
    w, sent = written(path, flushes=flushes, stale=True)
    assert w.counts == {'/clock': 5, '/gps/fix': 0, '/test/text': 2}
    info = meta(path)
    assert info['relative_file_paths'] == ['run_0.mcap'] and info['message_count'] == 7
    assert info['ros_distro'] == 'jazzy'
    assert sorted(p.name for p in path.iterdir()) == ['metadata.yaml', 'run_0.mcap']   # no segment, no temporary
    assert messages(path) == sent
    assert chunk_compressions(path / 'run_0.mcap') == {'zstd'}
    counts = {t['topic_metadata']['name']: t['message_count'] for t in info['topics_with_message_count']}
    assert counts == {'/clock': 5, '/test/text': 2}
    with Reader(path) as reader:   # the offered QoS kept through the merge
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    assert [q.depth for q in qos['/clock']] == [10000] and len(qos['/test/text']) == 1


def test_without_consolidation_the_segments_stay_and_the_metadata_lists_them_all(tmp_path):
    path = tmp_path / 'run'
    written(path, flushes=(0, 2), consolidate=False)
    info = meta(path)
    assert info['relative_file_paths'] == ['run_0.mcap', 'run_1.mcap', 'run_2.mcap']
    assert [f['path'] for f in info['files']] == info['relative_file_paths']
    assert info['message_count'] == 7
    counts = {t['topic_metadata']['name']: t['message_count'] for t in info['topics_with_message_count']}
    assert counts == {'/clock': 5, '/test/text': 2}   # summed over the segments
    # 1000 ns (the first message) to 5000 ns (the last)
    assert info['starting_time']['nanoseconds_since_epoch'] == 1_000 and info['duration']['nanoseconds'] == 4_000
    assert len(messages(path)) == 7
    assert chunk_compressions(path / 'run_0.mcap') != {'zstd'}   # not finished: the segment's uncompressed chunks


def test_one_segment_is_finished_but_not_merged_and_an_empty_bag_has_empty_metadata(tmp_path):
    path = tmp_path / 'one'
    _, sent = written(path, flushes=())
    assert meta(path)['relative_file_paths'] == ['one_0.mcap'] and messages(path) == sent
    assert chunk_compressions(path / 'one_0.mcap') == {'zstd'}
    empty = tmp_path / 'empty'
    with bagio.SegmentedBagWriter(empty) as w:
        w.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    info = meta(empty)
    assert info['message_count'] == 0 and info['relative_file_paths'] == [] and info['version'] == 9
    assert info['storage_identifier'] == 'mcap' and info['topics_with_message_count'] == []
    assert sorted(p.name for p in empty.iterdir()) == ['metadata.yaml']


def test_the_flush_interval_closes_a_segment_when_it_has_passed(tmp_path):
    path = tmp_path / 'timed'
    clock = FakeClock()
    w = bagio.SegmentedBagWriter(path, flush_interval_s=2.0)
    w._time = clock
    w._last_flush = clock.t
    w.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    w.write_raw('/clock', 1, clock_cdr(1))
    clock.t += 1.999
    w.write_raw('/clock', 2, clock_cdr(2))
    assert w._segment_index == 0 and meta(path)['relative_file_paths'] == []   # still in the open segment
    clock.t += 0.001
    w.write_raw('/clock', 3, clock_cdr(3))   # 2.0 s after the last flush: this write closes the segment
    assert w._segment_index == 1 and meta(path)['relative_file_paths'] == ['timed_0.mcap']
    assert meta(path)['message_count'] == 3
    json.loads((path / 'metadata.yaml').read_text())   # while running, the metadata is JSON (YAML 1.2)
    w.write_raw('/clock', 4, clock_cdr(4))
    assert w._segment_index == 1
    w.close()
    assert [t for _, t, _ in messages(path)] == [1, 2, 3, 4]


def test_a_topic_with_its_own_message_definition_keeps_it(tmp_path):
    path = tmp_path / 'msgdef'
    text = 'int32 data\n'
    w = bagio.SegmentedBagWriter(path)
    w.add_topic('custom/topic', 'example_msgs/msg/Int', msgdef=(text, 'RIHS01_' + '0' * 64))
    w.add_topic('custom/topic', 'other/msg/Type')   # a second add keeps the first
    w.write_raw('custom/topic', 5, b'\x00\x01\x00\x00\x2a\x00\x00\x00')
    w.close()
    with Reader(path) as reader:
        (conn,) = reader.connections
        assert conn.topic == '/custom/topic' and conn.msgtype == 'example_msgs/msg/Int'
        assert conn.msgdef.data == text and conn.digest == 'RIHS01_' + '0' * 64
        assert conn.ext.offered_qos_profiles[0].durability == QosDurability.VOLATILE


def test_a_writer_refuses_an_existing_bag_unless_told_to_overwrite(tmp_path):
    path = tmp_path / 'bag'
    path.mkdir()
    (path / 'old.txt').write_text('x')
    for make in (bagio.SegmentedBagWriter, bagio.BagWriter):
        with pytest.raises(bagio.BagError, match=f'{path}: output bag already exists'):
            make(path)
    w = bagio.SegmentedBagWriter(path, overwrite=True)
    assert not (path / 'old.txt').exists()
    w.close()
    (path / 'old.txt').write_text('x')
    with bagio.BagWriter(path, overwrite=True) as bw:
        bw.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        bw.add_topic('clock', 'rosgraph_msgs/msg/Clock')   # the same topic: kept once
        bw.write_raw('clock', 10, clock_cdr(1))
        bw.write_raw('clock', 15, clock_cdr(3))
        bw.write('/clock', 20, CLOCK(clock=TIME(sec=2, nanosec=14)))
    assert not (path / 'old.txt').exists() and bw.counts == {'/clock': 3}
    assert messages(path) == [('/clock', 10, clock_cdr(1)), ('/clock', 15, clock_cdr(3)), ('/clock', 20, clock_cdr(2))]
    info = meta(path)
    assert info['ros_distro'] == 'jazzy'
    assert chunk_compressions(path / info['relative_file_paths'][0]) == {'zstd'}
    bw.close()   # a second close does nothing


def test_custom_data_is_added_merged_and_read_back_as_text(tmp_path):
    path = tmp_path / 'bag'
    written(path, flushes=())
    assert bagio.custom_data(path) == {}
    bagio.set_custom_data(path, {'route': 'koblenz_trier', 'seed': 3})
    bagio.set_custom_data(path, {'seed': 4.5, 'version': 'abc'})
    assert bagio.custom_data(path) == {'route': 'koblenz_trier', 'seed': '4.5', 'version': 'abc'}
    assert meta(path)['message_count'] == 7   # the rest of the metadata unchanged
    assert not (path / '.metadata.yaml.tmp').exists()
    assert len(messages(path)) == 7
    missing = tmp_path / 'nothing'
    for call in (lambda: bagio.custom_data(missing), lambda: bagio.set_custom_data(missing, {'a': 'b'})):
        with pytest.raises(bagio.BagError, match=f'{missing}: not a rosbag2 bag \\(no metadata.yaml\\)'):
            call()
    bad = tmp_path / 'bad'
    bad.mkdir()
    (bad / 'metadata.yaml').write_text('other: {}\n')
    with pytest.raises(bagio.BagError, match='metadata.yaml: not rosbag2 metadata'):
        bagio.custom_data(bad)
    (bad / 'metadata.yaml').write_text('a: [\n')
    with pytest.raises(bagio.BagError, match='not rosbag2 metadata'):
        bagio.custom_data(bad)


def test_the_offered_qos_of_a_topic():
    latched = bagio.latched_qos()
    assert latched.durability == QosDurability.TRANSIENT_LOCAL and latched.depth == 1
    assert latched.reliability == QosReliability.RELIABLE
    (stream,) = bagio.offered_qos('/vehicle/state')
    assert stream.durability == QosDurability.VOLATILE and stream.depth == 10000
    assert stream.reliability == QosReliability.RELIABLE
    assert bagio.offered_qos('route/profile')[0].durability == QosDurability.TRANSIENT_LOCAL
    assert bagio.offered_qos('predictor/prediction')[0].depth == 200
    assert bagio.offered_qos('/diagnostics')[0].depth == 100
    assert bagio.offered_qos('unknown/topic')[0].depth == 10000
    assert bagio.offered_qos('unknown/topic', latched=True)[0].depth == 1
    assert latched.deadline.sec == 0x7FFFFFFF and latched.deadline.nsec == 0xFFFFFFFF
    assert not latched.avoid_ros_namespace_conventions


class Conn:
    """A bag connection's topic and type, as check_topic_types reads them."""

    def __init__(self, topic, msgtype):
        self.topic, self.msgtype = topic, msgtype


def test_the_topic_type_check_names_the_topic_and_both_types():
    bagio.check_topic_types('b', [Conn('/vehicle/state', 'aux_msgs/msg/VehicleState'), Conn('x', 'y/msg/Z')])
    with pytest.raises(bagio.BagError, match='^b: topic /vehicle/state has type std_msgs/msg/String, expected '
                                             'aux_msgs/msg/VehicleState$'):
        bagio.check_topic_types('b', [Conn('/vehicle/state', 'std_msgs/msg/String')])
    with pytest.raises(bagio.BagError, match='topic plant/state has type'):
        bagio.check_topic_types('b', [Conn('plant/state', 'std_msgs/msg/String')])
    with pytest.raises(bagio.BagError, match='topic /clock has type'):
        bagio.check_topic_types('b', [Conn('/clock', 'std_msgs/msg/String')])


def test_read_messages_selects_topics_in_either_spelling_and_names_them_as_asked(tmp_path):
    path = tmp_path / 'bag'
    written(path, flushes=())
    got = list(bagio.read_messages(path, ['/clock']))
    assert [t for t, _, _ in got] == ['/clock'] * 5 and [s for _, s, _ in got] == [1000, 2000, 3000, 4000, 5000]
    assert [m.clock.sec for _, _, m in got] == [0, 1, 2, 3, 4]
    assert {t for t, _, _ in bagio.read_messages(path)} == {'/clock', '/test/text'}
    assert [t for t, _, _ in bagio.read_messages(path, ['test/text'])] == ['test/text'] * 2
    with pytest.raises(bagio.BagError, match='no metadata.yaml'):
        list(bagio.read_messages(tmp_path / 'none'))


def test_the_message_files_are_found_without_the_ament_index(monkeypatch, tmp_path):
    """The installed share directory first; else aux_msgs/msg in src/ or beside a parent of the module."""
    import ament_index_python.packages as index
    installed = bagio.aux_msgs_dir()
    assert installed == bagio.pathlib.Path(index.get_package_share_directory('aux_msgs')) / 'msg'
    assert (installed / 'AuxCommand.msg').is_file()

    def missing(name):
        raise index.PackageNotFoundError(name)

    monkeypatch.setattr(index, 'get_package_share_directory', missing)
    source = bagio.aux_msgs_dir()
    assert source.name == 'msg' and source.parent.name == 'aux_msgs'
    assert sorted(p.stem for p in source.glob('*.msg')) == sorted(bagio.AUX_MSG_TYPES)

    module = tmp_path / 'ws' / 'lib' / 'aux_common' / 'bagio.py'
    monkeypatch.setattr(bagio, '__file__', str(module))
    with pytest.raises(bagio.BagError, match=r'^cannot find the aux_msgs \.msg files \(neither installed nor in the '
                                             r'source tree\)$'):
        bagio.aux_msgs_dir()
    beside = tmp_path / 'ws' / 'lib' / 'aux_msgs' / 'msg'
    beside.mkdir(parents=True)
    assert bagio.aux_msgs_dir() == beside
    in_src = tmp_path / 'ws' / 'lib' / 'aux_common' / 'src' / 'aux_msgs' / 'msg'
    in_src.mkdir(parents=True)
    assert bagio.aux_msgs_dir() == in_src   # the nearer parent first


def test_the_merge_orders_by_log_time_across_segments_and_keeps_arrival_order_in_ties(tmp_path):
    """A lagging node's messages arrive after later stamps and land in a later segment; equal stamps keep arrival."""
    path = tmp_path / 'lag'
    w = bagio.SegmentedBagWriter(path, flush_interval_s=1e6)
    w.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    w.add_topic('/late', 'rosgraph_msgs/msg/Clock')
    arrivals = [('/clock', 3, 0), ('/clock', 5, 1), 'flush', ('/late', 1, 2), ('/clock', 5, 3), ('/late', 5, 4),
                'flush', ('/late', 3, 5), ('/clock', 2, 6)]
    for item in arrivals:
        if item == 'flush':
            w.flush()
        else:
            w.write_raw(item[0], item[1], clock_cdr(item[2]))
    w.close()
    expected = [('/late', 1, 2), ('/clock', 2, 6), ('/clock', 3, 0), ('/late', 3, 5), ('/clock', 5, 1),
                ('/clock', 5, 3), ('/late', 5, 4)]
    assert messages(path) == [(t, s, clock_cdr(k)) for t, s, k in expected]
    info = meta(path)
    assert info['files'] == [{'duration': {'nanoseconds': 4}, 'message_count': 7, 'path': 'lag_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': 1}}]
    with open(path / 'lag_0.mcap', 'rb') as f:
        reader = make_reader(f)
        (record,) = list(reader.iter_metadata())   # the file's own rosbag2 record names the file itself
        assert yaml.safe_load(record.metadata['serialized_metadata'])['relative_file_paths'] == ['lag_0.mcap']
        assert sorted(ch.topic for ch in reader.get_summary().channels.values()) == ['/clock', '/late']


def _mcap_content(path):
    """A file's header profile, schemas, channels, metadata records and messages, by value (not by id)."""
    with open(path, 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = sorted((s.name, s.encoding, bytes(s.data)) for s in summary.schemas.values())
        channels = sorted((c.topic, c.message_encoding, summary.schemas[c.schema_id].name,
                           tuple(sorted(c.metadata.items()))) for c in summary.channels.values())
        records = {r.name: dict(r.metadata) for r in reader.iter_metadata()}
        msgs = [(c.topic, m.log_time, m.publish_time, m.sequence, bytes(m.data))
                for _, c, m in reader.iter_messages(log_time_order=False)]
        return reader.get_header().profile, schemas, channels, records, msgs


def test_a_segment_holds_what_rosbags_own_writer_writes_for_the_same_messages(tmp_path):
    """
    A segment carries what rosbags' Writer writes for the same messages.

    The segments are written with the mcap library (rosbags' Writer spends most of a flush in YAML); each must
    carry what rosbags' rosbag2 Writer writes: its metadata (counts, times, every topic's QoS and hash), the
    schemas, the channels with their offered QoS text, the messages with their times, and its rosbag2 record.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    mine = tmp_path / 'mine'
    w = bagio.SegmentedBagWriter(mine)
    w.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    w.add_topic('test/text', 'std_msgs/msg/String')
    w.add_topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', latched=True)
    texts = [bytes(STORE.serialize_cdr(STORE.types['std_msgs/msg/String'](data=f't{k}'), 'std_msgs/msg/String'))
             for k in range(3)]
    sent = [('/clock', 2_000, clock_cdr(2)), ('/test/text', 500, texts[0]), ('/clock', 1_000, clock_cdr(1)),
            ('/test/text', 3_000, texts[1]), ('/clock', 3_000, clock_cdr(3)), ('/test/text', 9_000, texts[2])]
    for topic, t, raw in sent:
        w.write_raw(topic, t, raw)
    w.close(consolidate=False)
    theirs = tmp_path / 'theirs'
    with Writer(theirs, version=9, storage_plugin=StoragePlugin.MCAP) as ref:
        conns = {}
        for topic, t, raw in sent:
            if topic not in conns:
                msgtype = {'/clock': 'rosgraph_msgs/msg/Clock', '/test/text': 'std_msgs/msg/String'}[topic]
                conns[topic] = ref.add_connection(topic, msgtype, typestore=STORE,
                                                  offered_qos_profiles=bagio.offered_qos(topic))
            ref.write(conns[topic], t, raw)
    a, b = meta(mine), meta(theirs)
    assert a['relative_file_paths'] == ['mine_0.mcap'] and b['relative_file_paths'] == ['theirs.mcap']
    for info in (a, b):
        info.pop('relative_file_paths')
        for f in info['files']:
            f.pop('path')
    a.pop('ros_distro')
    b.pop('ros_distro')
    assert a == b
    assert a['message_count'] == 6 and a['starting_time']['nanoseconds_since_epoch'] == 500
    assert a['duration']['nanoseconds'] == 8_500
    mine_file, theirs_file = _mcap_content(mine / 'mine_0.mcap'), _mcap_content(theirs / 'theirs.mcap')
    assert mine_file[:3] == theirs_file[:3] and mine_file[4] == theirs_file[4]
    ours, rosbags_record = (yaml.safe_load(c[3]['rosbag2']['serialized_metadata']) for c in (mine_file, theirs_file))
    for info in (ours, rosbags_record):
        info.pop('relative_file_paths')
        for f in info['files']:
            f.pop('path')
    assert ours == rosbags_record
    assert not list(mine.glob('.*'))   # no temporary left after a flush
