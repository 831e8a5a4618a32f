"""
A bag with every custom interface reads back identically.

Written with rosbags (MCAP, metadata v9); its bytes deserialize with rclpy to the same content.
"""
import random

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from support.msgfill import as_plain, aux_classes, fill
import yaml

from aux_common import bagio


def rclpy_to_rosbags(msg, store, msgtype):
    """Convert by serializing with rclpy and deserializing with rosbags (two independent CDR codecs)."""
    return store.deserialize_cdr(serialize_message(msg), msgtype)


def test_bag_with_every_interface_round_trips(tmp_path):
    rng = random.Random(3)
    store = bagio.typestore()
    originals = {}
    path = tmp_path / 'all_types'
    with bagio.BagWriter(path) as writer:
        for i, (name, cls) in enumerate(aux_classes().items()):
            msgtype = f'aux_msgs/msg/{name}'
            topic = f'test/{name}'
            writer.add_topic(topic, msgtype, latched=(name == 'RouteProfile'))
            originals[topic] = [fill(cls(), rng) for _ in range(4)]
            for k, msg in enumerate(originals[topic]):
                writer.write(topic, 1_000_000_000 * (k + 1) + i, rclpy_to_rosbags(msg, store, msgtype))
    meta = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9
    assert meta['storage_identifier'] == 'mcap'
    assert all(f.endswith('.mcap') for f in meta['relative_file_paths'])
    assert meta['message_count'] == 4 * len(originals)

    back = {}
    for topic, _, msg in bagio.read_messages(path):
        back.setdefault(topic, []).append(msg)
    assert set(back) == {'/' + t for t in originals}      # stored fully qualified, as rosbag2 does
    for topic, msgs in originals.items():
        assert [as_plain(m) for m in msgs] == [as_plain(m) for m in back['/' + topic]], topic

    # The raw bytes stored in the bag deserialize with rclpy (rosidl's own type support).
    from rosbags.highlevel import AnyReader
    classes = aux_classes()
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            name = conn.msgtype.rsplit('/', 1)[1]
            msg = deserialize_message(bytes(raw), classes[name])
            assert as_plain(msg) in [as_plain(m) for m in originals[conn.topic.lstrip('/')]]


def test_latched_topic_carries_transient_local_qos(tmp_path):
    path = tmp_path / 'latched'
    store = bagio.typestore()
    with bagio.BagWriter(path) as writer:
        writer.add_topic('route/profile', 'aux_msgs/msg/RouteProfile', latched=True)
        msg = store.types['aux_msgs/msg/RouteProfile'](
            header=bagio.make_header(store,
                                     5), name='x', distance_m=np.zeros(1), altitude_m=np.zeros(1), grade=np.zeros(1),
            speed_limit_mps=np.full(1, 20.0), stop_duration_s=np.zeros(1), latitude_deg=np.zeros(0),
            longitude_deg=np.zeros(0))
        writer.write('route/profile', 5, msg)
    text = (path / 'metadata.yaml').read_text()
    assert 'transient_local' in text
