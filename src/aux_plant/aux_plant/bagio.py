"""Road and results bags: rosbag2 MCAP (metadata version 9) through the rosbags library.

The aux_msgs types are registered from the interface package's own ``.msg`` files, so bags and
interfaces cannot drift. Pure Python: no rclpy.
"""
from __future__ import annotations

import os
import pathlib
from typing import Iterator

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

AUX_MSG_TYPES = ('AuxCommand', 'ControllerStatus', 'ExternalVariables', 'PlantState', 'Prediction',
                 'RouteProfile', 'VehicleState')


class BagError(Exception):
    """A bag that cannot be read or written as asked; the message names the bag and the problem."""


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
    infinite = QosTime(sec=0x7FFFFFFF, nsec=0xFFFFFFFF)
    return Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
               infinite, infinite, QosLiveliness.AUTOMATIC, infinite, False)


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

    def add_topic(self, topic: str, msgtype: str, latched: bool = False) -> None:
        if topic in self._connections:
            return
        qos = [latched_qos()] if latched else ()
        self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=self.store,
                                                               offered_qos_profiles=qos)
        self.counts[topic] = 0

    def write(self, topic: str, stamp_ns: int, msg) -> None:
        conn = self._connections[topic]
        self._writer.write(conn, int(stamp_ns), self.store.serialize_cdr(msg, conn.msgtype))
        self.counts[topic] += 1

    def write_raw(self, topic: str, stamp_ns: int, data: bytes) -> None:
        self._writer.write(self._connections[topic], int(stamp_ns), data)
        self.counts[topic] += 1


def read_messages(path: str | os.PathLike, topics: list[str] | None = None) -> Iterator[tuple[str, int, object]]:
    """Yield (topic, log time [ns], deserialized message) from a bag, in log-time order."""
    from rosbags.highlevel import AnyReader
    path = pathlib.Path(path)
    if not (path / 'metadata.yaml').exists() and not path.suffix == '.mcap':
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    try:
        with AnyReader([path], default_typestore=typestore()) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            for conn, timestamp, raw in reader.messages(connections=conns):
                yield conn.topic, timestamp, reader.deserialize(raw, conn.msgtype)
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
