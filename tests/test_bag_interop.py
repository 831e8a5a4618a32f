"""
Road and results bags open with a reader nobody here wrote.

The ``mcap`` library and its ROS 2 decoder (``mcap-ros2-support``) decode every message; the chunks
are zstd-compressed, the topic names fully qualified, every channel carries its offered QoS
profiles, and metadata.yaml says jazzy.
"""
import pathlib

import numpy as np
import pytest
import yaml

from aux_common.road_bag import read_road_bag, write_road_bag

ROOT = pathlib.Path(__file__).resolve().parents[1]


def decode_all(bag: pathlib.Path):
    """(topic -> count, chunk compressions, channel metadata by topic) decoding every message with mcap_ros2."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    counts, compressions, channels = {}, set(), {}
    for path in sorted(bag.glob('*.mcap')):
        with open(path, 'rb') as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            compressions |= {c.compression for c in summary.chunk_indexes}
            channels.update({c.topic: dict(c.metadata) for c in summary.channels.values()})
            for _schema, channel, _message, decoded in reader.iter_decoded_messages():
                assert decoded is not None
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts, compressions, channels


def check_bag(bag: pathlib.Path):
    from rosbags.rosbag2 import Reader
    counts, compressions, channels = decode_all(bag)
    with Reader(bag) as reader:     # the same counts through rosbags
        assert counts == {c.topic: c.msgcount for c in reader.connections}
    assert compressions == {'zstd'}
    assert all(topic.startswith('/') for topic in counts), sorted(counts)
    assert all(meta.get('offered_qos_profiles', '').strip() not in ('', '[]') for meta in channels.values()), channels
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['ros_distro'] == 'jazzy'
    return counts, channels


def test_a_road_bag_decodes_with_mcap_ros2(tmp_path):
    from support.road_bags import short_hill_route
    from aux_truck.simulation import simulate_route
    route = short_hill_route()
    trace = simulate_route(route, dt_s=1.0)
    write_road_bag(route, trace, tmp_path / 'road')
    counts, channels = check_bag(tmp_path / 'road')
    assert set(counts) == {'/clock', '/vehicle/state', '/vehicle/external_variables', '/gps/fix', '/route/profile'}
    assert counts['/vehicle/state'] == len(trace) and counts['/route/profile'] == 1
    assert 'transient_local' in channels['/route/profile']['offered_qos_profiles']
    assert 'volatile' in channels['/vehicle/state']['offered_qos_profiles']
    # and it reads back as written (our reader, fully qualified names)
    back = read_road_bag(tmp_path / 'road', require_route=True)
    assert np.array_equal(back.trace.speed_mps, trace.speed_mps)


def test_a_results_bag_decodes_with_mcap_ros2(tmp_path, bundled_road):
    from aux_bringup.closed_loop import run_closed_loop, write_run_bag
    from aux_controller.factory import load_settings
    road = bundled_road('sodertalje_norrkoping').slice(0, 300)
    write_run_bag(tmp_path / 'results', run_closed_loop(road, 'rule_based', load_settings()))
    counts, _ = check_bag(tmp_path / 'results')
    assert counts['/vehicle/state'] == 300 and counts['/plant/state'] == 301, counts


def test_an_in_process_results_bag_holds_the_commands_as_the_graph_records_them(tmp_path, bundled_road):
    """
    controller/command is what the controller sent (NaN for the traditional truck, as its node publishes it).

    plant/state is what the plant ran: an in-process bag reads like a graph one.
    """
    from aux_bringup.closed_loop import run_closed_loop, write_run_bag
    from aux_bringup.results import load_results
    from aux_controller.factory import load_settings
    road = bundled_road('sodertalje_norrkoping').slice(0, 120)
    for name in ('traditional', 'rule_based'):
        run = run_closed_loop(road, name, load_settings())
        write_run_bag(tmp_path / name, run)
        res = load_results(tmp_path / name)
        cmd, plant = res['command'], res['plant']
        assert list(cmd['mode']) == list(run['modes']) and len(cmd['t_s']) == 120
        if name == 'traditional':   # no command: the belt-driven units run at the engine's speed
            assert np.all(np.isnan(cmd['pump_speed'])) and np.all(np.isnan(cmd['generator_power']))
            assert np.all(np.isfinite(plant['pump_speed'][1:])) and np.all(plant['pump_speed'][1:] > 0.0)
        else:
            for field, key in (('pump_speed', 'command_u1'), ('fan_speed', 'command_u2'),
                               ('generator_power', 'command_u3')):
                np.testing.assert_array_equal(cmd[field], run['series'][key])
            assert len(set(np.round(cmd['pump_speed'], 6))) > 1   # a rule that acts, not a constant


@pytest.mark.parametrize('name', ['koblenz_trier', 'sodertalje_gothenburg', 'sodertalje_norrkoping',
                                  'vecto_long_haul'])
def test_every_bundled_bag_decodes_with_mcap_ros2(name):
    check_bag(ROOT / 'bags' / name)
