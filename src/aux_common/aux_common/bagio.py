"""
Road and results bags: rosbag2 MCAP (metadata version 9) through the rosbags library.

The results writer's segments and its merged file go through the ``mcap`` library.

The aux_msgs types are registered from the interface package's own ``.msg`` files, so bags and
interfaces cannot drift. Pure Python: no rclpy.
"""
from __future__ import annotations

import os
import pathlib
from typing import Iterator

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_types_from_msg, get_typestore, Stores

from aux_common.topics import GRAPH_TOPICS, QOS_PURPOSES, qualified, relative, TOPIC_QOS

AUX_MSG_TYPES = ('AuxCommand', 'ControllerStatus', 'ExternalVariables', 'PlantState', 'Prediction',
                 'RouteProfile', 'VehicleState')


class BagError(ValueError):
    """A bag that cannot be read or written as asked; the message names the bag and the problem."""


# The graph's topics and their types (TOPICS.md): a bag holding one of these names with another type
# is refused by the readers. Names are relative; a leading '/' in a bag is ignored.
TOPIC_TYPES = {topic: msgtype for topic, (msgtype, _) in GRAPH_TOPICS.items()}


def check_topic_types(path, connections) -> None:
    """Raise BagError when a bag's connection carries one of the graph's topic names with the wrong type."""
    for conn in connections:
        name = conn.topic if conn.topic in TOPIC_TYPES else conn.topic.lstrip('/')
        expected = TOPIC_TYPES.get(name)
        if expected is not None and conn.msgtype != expected:
            raise BagError(f'{path}: topic {conn.topic} has type {conn.msgtype}, expected {expected}')


def aux_msgs_dir() -> pathlib.Path:
    """Directory holding aux_msgs' .msg files: the installed share dir, else the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory
        share = pathlib.Path(get_package_share_directory('aux_msgs')) / 'msg'
        if share.is_dir():
            return share
    except Exception:  # noqa: BLE001 - not installed or no ament index: fall back to the source
        pass
    here = pathlib.Path(__file__).resolve()
    for parent in here.parents:
        candidate = parent / 'src' / 'aux_msgs' / 'msg'
        if candidate.is_dir():
            return candidate
        candidate = parent / 'aux_msgs' / 'msg'
        if candidate.is_dir():
            return candidate
    raise BagError('cannot find the aux_msgs .msg files (neither installed nor in the source tree)')


_TYPESTORE = None


def typestore():
    """The Jazzy typestore with every aux_msgs type registered from its .msg file."""
    global _TYPESTORE
    if _TYPESTORE is None:
        store = get_typestore(Stores.ROS2_JAZZY)
        types = {}
        msg_dir = aux_msgs_dir()
        for name in AUX_MSG_TYPES:
            text = (msg_dir / f'{name}.msg').read_text()
            types.update(get_types_from_msg(text, f'aux_msgs/msg/{name}'))
        store.register(types)
        _TYPESTORE = store
    return _TYPESTORE


def latched_qos() -> Qos:
    """RELIABLE, TRANSIENT_LOCAL, depth 1: 'latest value, late joiners get it' (route profile)."""
    return purpose_qos('latched')


def purpose_qos(purpose: str) -> Qos:
    """The rosbags Qos of a purpose of aux_common.topics.QOS_PURPOSES (what the nodes offer)."""
    q = QOS_PURPOSES[purpose]
    infinite = QosTime(sec=0x7FFFFFFF, nsec=0xFFFFFFFF)
    reliability = QosReliability.RELIABLE if q['reliable'] else QosReliability.BEST_EFFORT
    return Qos(QosHistory.KEEP_LAST, q['depth'], reliability,
               QosDurability.TRANSIENT_LOCAL if q['latched'] else QosDurability.VOLATILE,
               infinite, infinite, QosLiveliness.AUTOMATIC, infinite, False)


def offered_qos(topic: str, latched: bool = False) -> list:
    """The offered QoS profiles a bag records for a topic: the graph's (TOPIC_QOS), else stream or latched."""
    purpose = TOPIC_QOS.get(relative(topic), 'latched' if latched else 'stream')
    return [purpose_qos(purpose)]


def finish_bag(path: str | os.PathLike) -> None:
    """
    Make a closed bag as rosbag2 writes it with its zstd storage preset.

    Every .mcap file is rewritten with zstd-compressed chunks (rosbags writes them uncompressed) and
    metadata.yaml gets ``ros_distro: jazzy``.

    Schemas, channels (with their offered QoS profiles), metadata records and messages are copied
    unchanged, through the ``mcap`` library.
    """
    import yaml
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer as McapWriter
    bag = pathlib.Path(path)
    meta_path = bag / 'metadata.yaml'
    meta = yaml.safe_load(meta_path.read_text())
    info = meta['rosbag2_bagfile_information']
    for name in info.get('relative_file_paths') or []:
        src = bag / name
        tmp = bag / f'.{name}.zstd'
        with open(src, 'rb') as fin, open(tmp, 'wb') as fout:
            reader = make_reader(fin)
            summary = reader.get_summary()
            out = McapWriter(fout, compression=CompressionType.ZSTD)
            header = reader.get_header()
            out.start(profile=header.profile, library=header.library)
            schema_ids, channel_ids = {}, {}
            for sid, schema in sorted(summary.schemas.items()):
                schema_ids[sid] = out.register_schema(schema.name, schema.encoding, schema.data)
            for cid, ch in sorted(summary.channels.items()):
                channel_ids[cid] = out.register_channel(ch.topic, ch.message_encoding, schema_ids.get(ch.schema_id, 0),
                                                        dict(ch.metadata))
            for record in reader.iter_metadata():
                out.add_metadata(record.name, dict(record.metadata))
            for _schema, channel, message in reader.iter_messages(log_time_order=True):
                out.add_message(channel_ids[channel.id], message.log_time, message.data, message.publish_time,
                                message.sequence)
            out.finish()
        tmp.replace(src)
    info['ros_distro'] = 'jazzy'
    tmp_meta = bag / '.metadata.yaml.tmp'
    tmp_meta.write_text(yaml.safe_dump(meta, sort_keys=False))
    tmp_meta.replace(meta_path)


def set_custom_data(path: str | os.PathLike, entries: dict[str, str]) -> None:
    """
    Add string entries to a closed bag's ``custom_data`` (rosbag2's metadata.yaml map of strings).

    The summaries use it to keep a run's inputs (route, settings, software version) with its bag.
    """
    import yaml
    meta_path = pathlib.Path(path) / 'metadata.yaml'
    if not meta_path.is_file():
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    meta = yaml.safe_load(meta_path.read_text())
    info = meta['rosbag2_bagfile_information']
    info['custom_data'] = {**(info.get('custom_data') or {}), **{str(k): str(v) for k, v in entries.items()}}
    tmp = meta_path.with_name('.metadata.yaml.tmp')
    tmp.write_text(yaml.safe_dump(meta, sort_keys=False))
    tmp.replace(meta_path)


def custom_data(path: str | os.PathLike) -> dict[str, str]:
    """The ``custom_data`` map of a bag's metadata.yaml (empty when it has none)."""
    import yaml
    meta_path = pathlib.Path(path) / 'metadata.yaml'
    if not meta_path.is_file():
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    try:
        info = yaml.safe_load(meta_path.read_text())['rosbag2_bagfile_information']
    except (yaml.YAMLError, TypeError, KeyError) as exc:
        raise BagError(f'{meta_path}: not rosbag2 metadata ({exc})') from None
    return {str(k): str(v) for k, v in (info.get('custom_data') or {}).items()}


class BagWriter:
    """Write a rosbag2 MCAP bag; use as a context manager so the bag is closed on any exit."""

    def __init__(self, path: str | os.PathLike, overwrite: bool = False):
        self.path = pathlib.Path(path)
        if self.path.exists():
            if not overwrite:
                raise BagError(f'{self.path}: output bag already exists (choose another --output or remove it)')
            import shutil
            shutil.rmtree(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._connections = {}
        self.counts: dict[str, int] = {}
        self.store = typestore()

    def __enter__(self) -> 'BagWriter':
        self._writer.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
            finish_bag(self.path)

    def add_topic(self, topic: str, msgtype: str, latched: bool = False) -> None:
        """A topic by its graph name ('vehicle/state' or '/vehicle/state'); stored fully qualified."""
        topic = qualified(topic)
        if topic in self._connections:
            return
        self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=self.store,
                                                               offered_qos_profiles=offered_qos(topic, latched))
        self.counts[topic] = 0

    def write(self, topic: str, stamp_ns: int, msg) -> None:
        topic = qualified(topic)
        conn = self._connections[topic]
        self._writer.write(conn, int(stamp_ns), self.store.serialize_cdr(msg, conn.msgtype))
        self.counts[topic] += 1

    def write_raw(self, topic: str, stamp_ns: int, data: bytes) -> None:
        topic = qualified(topic)
        self._writer.write(self._connections[topic], int(stamp_ns), data)
        self.counts[topic] += 1


def read_messages(path: str | os.PathLike, topics: list[str] | None = None) -> Iterator[tuple[str, int, object]]:
    """Yield (topic, log time [ns], deserialized message) from a bag, in log-time order (``topics``: only these)."""
    from rosbags.highlevel import AnyReader
    path = pathlib.Path(path)
    if not (path / 'metadata.yaml').exists() and not path.suffix == '.mcap':
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    try:
        with AnyReader([path], default_typestore=typestore()) as reader:
            # asked-for topics match in either spelling ('vehicle/state', '/vehicle/state') and come back
            # spelled as asked; without a selection, as the bag stores them (fully qualified in new bags)
            wanted = None if topics is None else {relative(t): t for t in topics}
            conns = [c for c in reader.connections if wanted is None or relative(c.topic) in wanted]
            check_topic_types(path, conns)
            if not conns:   # none of the topics asked for (rosbags reads every connection for an empty list)
                return
            for conn, timestamp, raw in reader.messages(connections=conns):
                name = conn.topic if wanted is None else wanted[relative(conn.topic)]
                yield name, timestamp, reader.deserialize(raw, conn.msgtype)
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags raises many kinds; name the bag
        raise BagError(f'{path}: cannot read bag: {exc}') from None


def stamp_ns(msg) -> int:
    """Nanoseconds of a message's header stamp."""
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def make_header(store, t_ns: int, frame_id: str = ''):
    Time = store.types['builtin_interfaces/msg/Time']
    Header = store.types['std_msgs/msg/Header']
    return Header(stamp=Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000)), frame_id=frame_id)


def aux_command(store, header, pump_speed: float, fan_speed: float, generator_power: float, mode: str, plan=None):
    """An aux_msgs/AuxCommand for a bag; plan = (step_s, [(u1, u2, u3), ...]) or None (no plan)."""
    import numpy as np
    step_s, values = plan if plan else (0.0, [])
    u = np.asarray(values, dtype=float).reshape(-1, 3)
    return store.types['aux_msgs/msg/AuxCommand'](
        header=header, pump_speed=float(pump_speed), fan_speed=float(fan_speed), generator_power=float(generator_power),
        mode=mode, plan_step_s=float(step_s), plan_pump_speed=u[:, 0].copy(), plan_fan_speed=u[:, 1].copy(),
        plan_generator_power=u[:, 2].copy())


def _qos_text(dumped) -> str:
    """Offered QoS profiles (as dump_qos_v9 gives them) as a channel's metadata text, as rosbags writes it."""
    from io import StringIO
    if isinstance(dumped, str):
        return dumped
    from ruamel.yaml import YAML
    stream, yaml = StringIO(), YAML(typ='safe')
    yaml.default_flow_style = False
    yaml.dump(dumped, stream)
    return stream.getvalue().strip()


def _sorted_keys(value):
    """Mappings with their keys in sorted order, at every depth (the order rosbags' YAML has)."""
    if isinstance(value, dict):
        return {key: _sorted_keys(value[key]) for key in sorted(value)}
    if isinstance(value, list):
        return [_sorted_keys(v) for v in value]
    return value


def _library() -> str:
    from importlib.metadata import version
    return f'aux_common.bagio, mcap-{version("mcap")}'


class SegmentedBagWriter:
    """
    A rosbag2 MCAP bag written as a series of closed files, so a crash loses little.

    Messages go into the current segment; every ``flush_interval_s`` of wall time (or on
    ``flush()``) the segment is closed, its ``.mcap`` moved into the bag directory and the bag's
    ``metadata.yaml`` rewritten to list every closed file (a split bag, as rosbag2 writes with
    ``--max-bag-duration``). After a clean ``close()`` everything is in the bag; after SIGKILL,
    every closed segment is readable and at most one flush interval of messages is lost (the open one is
    a ``.NAME_K.mcap.part`` file, left behind). Raw CDR bytes are written as received (no re-encoding).
    Segments are written with the ``mcap`` library, with what rosbags' rosbag2 Writer puts in a file
    (schemas, channels with their offered QoS, the rosbag2 record, metadata); rosbags' Writer spent most
    of a flush in YAML (doc/architecture.md, "The recorder's flushes").
    """

    def __init__(self, path: str | os.PathLike, flush_interval_s: float = 1.0, overwrite: bool = False):
        import shutil
        import time
        self._time = time
        self.path = pathlib.Path(path)
        if not flush_interval_s > 0 or flush_interval_s == float('inf'):
            raise BagError(f'{self.path}: flush interval must be a finite number > 0 s, got {flush_interval_s}')
        if self.path.exists():
            if not overwrite:
                raise BagError(f'{self.path}: output bag already exists (choose another --output or remove it)')
            shutil.rmtree(self.path)
        self.path.mkdir(parents=True)
        self.flush_interval_s = float(flush_interval_s)
        self.store = typestore()
        self._topics: dict[str, tuple[str, bool]] = {}
        self._closed: list[dict] = []
        self._writer = None
        self._conns: dict[str, int] = {}
        self._records: dict[str, dict] = {}
        self._file = None
        self._segment_index = 0
        self._segment_count = 0
        self._last_flush = time.monotonic()
        self.counts: dict[str, int] = {}
        self._write_metadata()

    def add_topic(self, topic: str, msgtype: str, latched: bool = False, msgdef: str | None = None) -> None:
        """A topic by its graph name ('vehicle/state' or '/vehicle/state'); stored fully qualified."""
        topic = qualified(topic)
        if topic not in self._topics:
            self._topics[topic] = (msgtype, latched, msgdef)
            self.counts[topic] = 0

    def _topic_record(self, topic: str) -> dict:
        """What a segment records of a topic, worked out once per bag (rosbags' add_connection does it per file)."""
        record = self._records.get(topic)
        if record is None:
            from rosbags.rosbag2.metadata import dump_qos_v9
            msgtype, latched, msgdef = self._topics[topic]
            if msgdef is None:
                text, _ = self.store.generate_msgdef(msgtype, ros_version=2)
                msgdef = (text, self.store.hash_rihs01(msgtype))
            record = {'msgtype': msgtype, 'msgdef': msgdef[0], 'rihs01': msgdef[1],
                      'encoding': 'ros2idl' if msgdef[0].startswith('=' * 80 + '\nIDL: ') else 'ros2msg',
                      'qos_profiles': dump_qos_v9(list(offered_qos(topic, latched)))}
            record['qos'] = _qos_text(record['qos_profiles'])
            self._records[topic] = record
        return record

    def _open_segment(self):
        from mcap.writer import CompressionType, Writer as McapWriter
        self._file = open(self.path / f'.{self.path.name}_{self._segment_index}.mcap.part', 'xb')
        self._writer = McapWriter(self._file, compression=CompressionType.NONE)
        self._writer.start(profile='ros2', library=_library())
        self._conns, self._schemas, self._seg_counts = {}, {}, {}
        self._seg_start, self._seg_end = 2 ** 63 - 1, 0
        self._segment_count = 0

    def _conn(self, topic):
        conn = self._conns.get(topic)
        if conn is None:
            record = self._topic_record(topic)
            sid = self._schemas.get(record['msgtype'])
            if sid is None:
                sid = self._schemas[record['msgtype']] = self._writer.register_schema(
                    record['msgtype'], record['encoding'], record['msgdef'].encode())
            conn = self._conns[topic] = self._writer.register_channel(
                topic, 'cdr', sid, {'offered_qos_profiles': record['qos']})
            self._seg_counts[topic] = 0
        return conn

    def write_raw(self, topic: str, stamp_ns: int, data: bytes) -> None:
        topic = qualified(topic)
        if self._writer is None:
            self._open_segment()
        stamp_ns = int(stamp_ns)
        self._writer.add_message(self._conn(topic), stamp_ns, data, stamp_ns, 0)
        self._seg_counts[topic] += 1
        self._seg_start = min(self._seg_start, stamp_ns)
        self._seg_end = max(self._seg_end, stamp_ns)
        self.counts[topic] += 1
        self._segment_count += 1
        if self._time.monotonic() - self._last_flush >= self.flush_interval_s:
            self.flush()

    def write(self, topic: str, stamp_ns: int, msg) -> None:
        self.write_raw(topic, stamp_ns, self.store.serialize_cdr(msg, self._topics[qualified(topic)][0]))

    def flush(self) -> None:
        """Close the current segment into the bag and rewrite metadata.yaml."""
        import yaml
        self._last_flush = self._time.monotonic()
        if self._writer is None:
            return
        name = f'{self.path.name}_{self._segment_index}.mcap'
        duration, count = max(0, self._seg_end - self._seg_start), self._segment_count
        # The segment's rosbag2 metadata, field for field as rosbags' Writer.close writes it.
        info = {'version': 9, 'storage_identifier': 'mcap', 'relative_file_paths': [name],
                'duration': {'nanoseconds': duration}, 'starting_time': {'nanoseconds_since_epoch': self._seg_start},
                'message_count': count,
                'topics_with_message_count': [
                    {'topic_metadata': {'name': topic, 'type': self._records[topic]['msgtype'],
                                        'serialization_format': 'cdr',
                                        'offered_qos_profiles': self._records[topic]['qos_profiles'],
                                        'type_description_hash': self._records[topic]['rihs01']},
                     'message_count': n} for topic, n in self._seg_counts.items()],
                'compression_format': '', 'compression_mode': '',
                'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': self._seg_start},
                           'duration': {'nanoseconds': duration}, 'message_count': count}],
                'custom_data': None, 'ros_distro': 'rosbags'}
        info = _sorted_keys(info)
        dumper = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)
        self._writer.add_metadata('rosbag2', {'serialized_metadata': yaml.dump(info, Dumper=dumper).strip()})
        self._writer.finish()
        self._file.close()
        pathlib.Path(self._file.name).rename(self.path / name)
        self._writer = self._file = None
        self._closed.append(info)
        self._segment_index += 1
        self._write_metadata()

    def _merged_info(self) -> dict:
        """The bag's metadata over every closed segment (rosbag2's fields; each segment's as rosbags wrote them)."""
        if not self._closed:
            return {'version': 9, 'storage_identifier': 'mcap', 'duration': {'nanoseconds': 0},
                    'starting_time': {'nanoseconds_since_epoch': 0}, 'message_count': 0,
                    'topics_with_message_count': [], 'compression_format': '', 'compression_mode': '',
                    'relative_file_paths': [], 'files': [], 'custom_data': {}, 'ros_distro': 'jazzy'}
        first = self._closed[0]
        info = dict(first.items())
        start = min(m['starting_time']['nanoseconds_since_epoch'] for m in self._closed)
        end = max(m['starting_time']['nanoseconds_since_epoch'] + m['duration']['nanoseconds']
                  for m in self._closed)
        info['starting_time'] = {'nanoseconds_since_epoch': start}
        info['duration'] = {'nanoseconds': end - start}
        info['message_count'] = sum(m['message_count'] for m in self._closed)
        topics = {}
        for m in self._closed:
            for t in m['topics_with_message_count']:
                key = t['topic_metadata']['name']
                if key in topics:
                    topics[key]['message_count'] += t['message_count']
                else:
                    topics[key] = {'topic_metadata': t['topic_metadata'], 'message_count': t['message_count']}
        info['topics_with_message_count'] = list(topics.values())
        info['relative_file_paths'] = [p for m in self._closed for p in m['relative_file_paths']]
        info['files'] = [f for m in self._closed for f in m.get('files', [])]
        return info

    def _write_metadata(self) -> None:
        tmp = self.path / '.metadata.yaml.tmp'
        # JSON is YAML (1.2), and json's C encoder keeps this cheap although it runs every flush and
        # lists every closed segment; the closed bag gets YAML as rosbag2 writes it.
        import json
        tmp.write_text(json.dumps({'rosbag2_bagfile_information': self._merged_info()}, indent=1))
        tmp.replace(self.path / 'metadata.yaml')

    def close(self, consolidate: bool = True) -> None:
        """
        Close the bag; with ``consolidate`` the segments are merged into one .mcap file with zstd chunks.
        PlotJuggler opens single files; the merged file is written beside them and swapped in atomically.
        """
        self.flush()
        if consolidate and self._closed:
            self._consolidate()

    def _consolidate(self) -> None:
        """
        The closed segments as one file, as rosbag2 writes it with its zstd storage preset, in one pass.

        Messages in log-time order (ties: segment, then position in it), every topic's channel and
        schema once (the first segment's that has it), the file's `rosbag2` metadata record and
        metadata.yaml (ros_distro jazzy) for the one file, through the ``mcap`` library.
        """
        import heapq
        import shutil
        import yaml
        from mcap.reader import make_reader
        from mcap.writer import CompressionType, Writer as McapWriter
        tmp = self.path / '.consolidated'
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir()
        final = f'{self.path.name}_0.mcap'
        merged = self._merged_info()
        info = {key: merged[key] for key in sorted(merged)}   # rosbags' key order
        info['relative_file_paths'] = [final]
        info['files'] = [{'duration': merged['duration'], 'message_count': merged['message_count'], 'path': final,
                          'starting_time': merged['starting_time']}]
        info['ros_distro'] = 'jazzy'
        text = yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False)
        segments = [self.path / p for p in merged['relative_file_paths']]
        files = [open(p, 'rb') for p in segments]
        try:
            readers = [make_reader(f) for f in files]
            with open(tmp / final, 'wb') as fout:
                out = McapWriter(fout, compression=CompressionType.ZSTD)
                header = readers[0].get_header()
                out.start(profile=header.profile, library=header.library)
                schema_ids, channel_ids, by_topic = {}, {}, {}
                for k, reader in enumerate(readers):
                    summary = reader.get_summary()
                    for cid, ch in sorted(summary.channels.items()):
                        if ch.topic not in by_topic:
                            schema = summary.schemas.get(ch.schema_id)
                            sid = 0
                            if schema is not None:
                                key = (schema.name, schema.encoding, schema.data)
                                if key not in schema_ids:
                                    schema_ids[key] = out.register_schema(*key)
                                sid = schema_ids[key]
                            by_topic[ch.topic] = out.register_channel(ch.topic, ch.message_encoding, sid,
                                                                      dict(ch.metadata))
                        channel_ids[k, cid] = by_topic[ch.topic]
                out.add_metadata('rosbag2', {'serialized_metadata': yaml.safe_dump(info, sort_keys=False)})

                def stream(k, reader):
                    for n, (_schema, channel, message) in enumerate(reader.iter_messages(log_time_order=True)):
                        yield message.log_time, k, n, channel_ids[k, channel.id], message
                for _t, _k, _n, cid, m in heapq.merge(*(stream(k, r) for k, r in enumerate(readers))):
                    out.add_message(cid, m.log_time, m.data, m.publish_time, m.sequence)
                out.finish()
        finally:
            for f in files:
                f.close()
        for path in segments:
            path.unlink()
        (tmp / final).rename(self.path / final)
        tmp_meta = self.path / '.metadata.yaml.tmp'
        tmp_meta.write_text(text)
        tmp_meta.replace(self.path / 'metadata.yaml')
        tmp.rmdir()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def check_finite_columns(path, topic: str, columns: dict, allow_nan=()) -> None:
    """
    Raise BagError at the first NaN or infinite value, naming the bag, topic, message index and field.
    ``allow_nan``: fields where NaN means 'not given'; infinity is still refused.
    """
    import numpy as np
    for field, values in columns.items():
        values = np.asarray(values, dtype=float)
        bad = np.isinf(values) if field in allow_nan else ~np.isfinite(values)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise BagError(f'{path}: {topic} message {k}: {field} is {values[k]} (NaN or infinite)')
