"""
The graph's fixed costs, one at a time in one process (doc/architecture.md, "the graph's fixed costs").

    python bench/fixed_costs.py construct plant            # import of the node's module and its constructor
    python bench/fixed_costs.py close results/DIR/rule_based_oracle --segments 40 --reference OLD_BAGIO.py
    python bench/fixed_costs.py discovery --tries 10       # two DDS participants: time until matched
    python bench/fixed_costs.py discovery --tries 10 --lease-announcement-s 0.25
    python bench/fixed_costs.py plant-step --steps 3000    # Plant.step and the PlantState fill
    python bench/fixed_costs.py plant-node results/DIR/rule_based_oracle --split   # the plant node per message

`construct`: rclpy.init, then the node module's import and its constructor with the graph's parameters
(plant, predictor with the oracle of --bag, controller rule_based or optimal, recorder, player: the bag
read). `close`: the messages of a results bag written again through SegmentedBagWriter in --segments
segments, closed; with --reference (a bagio.py of another version, e.g. `git show
2fc921a:src/aux_common/aux_common/bagio.py > results/bagio_2fc921a.py`) closed by both and compared:
metadata.yaml, channels, messages in file and log-time order. `plant-node`: a results bag's
vehicle/state and controller/command messages, in the order a lockstep run delivers them, through the
plant node's own callbacks (a node built in process, its publishers replaced by no-ops); CPU per step,
with --split also per part (those functions timed by wrappers, a second pass). `discovery`: a participant with a
publisher, then a second one with a subscription, in one process; how long until DDS matched them.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import pathlib
import random
import shutil
import sys
import tempfile
import time


def construct(node: str, bag: str) -> None:
    import rclpy
    from rclpy.parameter import Parameter
    rclpy.init()
    t0 = time.perf_counter()
    if node == 'plant':
        from aux_plant.plant_node import PlantNode
        PlantNode(parameter_overrides=[Parameter('drive_variant', value='electric'), Parameter('lockstep', value=True)])
    elif node == 'predictor':
        from aux_predictor.predictor_node import PredictorNode
        PredictorNode(parameter_overrides=[Parameter('mode', value='oracle'), Parameter('horizon_s', value=1200.0),
                                           Parameter('road_bag', value=str(pathlib.Path(bag).resolve()))])
    elif node in ('rule_based', 'optimal'):
        from aux_controller.controller_node import ControllerNode
        ControllerNode(parameter_overrides=[Parameter('controller', value=node), Parameter('lockstep', value=True)])
    elif node == 'recorder':
        from aux_bringup.record_node import Recorder
        out = pathlib.Path(tempfile.mkdtemp()) / 'bag'
        Recorder(str(out), ['vehicle/state', 'plant/state'], 1.0, False)
    else:
        from aux_bringup.play_node import load_steps
        load_steps(bag)
    print(f'{node}: import and construction {time.perf_counter() - t0:.2f} s, load {os.getloadavg()[0]:.1f}')
    rclpy.try_shutdown()


def _write_and_close(module, path, topics, msgs, segments):
    if path.exists():
        shutil.rmtree(path)
    w = module.SegmentedBagWriter(path, flush_interval_s=1e9)
    for topic, msgtype in topics:
        w.add_topic(topic, msgtype)
    per = len(msgs) // segments + 1
    for i, (topic, t_ns, raw) in enumerate(msgs):
        w.write_raw(topic, t_ns, raw)
        if (i + 1) % per == 0:
            w.flush()
    c0 = time.process_time()
    w.close()
    return time.process_time() - c0


def _closed_bag(path):
    import yaml
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    (name,) = info['relative_file_paths']
    for key in ('relative_file_paths', 'files'):   # the file's name differs with the directory's
        info[key] = yaml.safe_load(yaml.safe_dump(info[key]).replace(name, 'NAME'))
    with open(path / name, 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = {c.topic: (c.message_encoding, dict(c.metadata), summary.schemas[c.schema_id].name,
                              summary.schemas[c.schema_id].data) for c in summary.channels.values()}
        in_file = [(c.topic, m.log_time, m.publish_time, m.sequence, bytes(m.data))
                   for _, c, m in reader.iter_messages(log_time_order=False)]
        compression = {c.compression for c in summary.chunk_indexes}
    with Reader(path) as r:
        read = [(c.topic, t, bytes(raw)) for c, t, raw in r.messages()]
    return {'metadata': info, 'channels': channels, 'in_file': in_file, 'read': read, 'compression': compression}


def close(bag: str, segments: int, reference: str | None, shuffle: bool) -> int:
    from rosbags.rosbag2 import Reader
    from aux_common import bagio
    with Reader(pathlib.Path(bag)) as r:
        topics = [(c.topic, c.msgtype) for c in r.connections]
        msgs = [(c.topic, t, bytes(raw)) for c, t, raw in r.messages()]
    if shuffle:   # arrival order not log-time order, across segments: each message moved up to 300 places
        rng = random.Random(1)
        msgs = [msgs[i] for i in sorted(range(len(msgs)), key=lambda i: i + rng.uniform(0.0, 300.0))]
    tmp = pathlib.Path(tempfile.mkdtemp())
    runs = {'this': bagio}
    if reference:
        spec = importlib.util.spec_from_file_location('reference_bagio', reference)
        runs['reference'] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(runs['reference'])
    out = {}
    for name, module in runs.items():
        cpu_s = _write_and_close(module, tmp / name, topics, msgs, segments)
        print(f'{name}: {len(msgs)} messages in {segments} segments closed in {cpu_s:.2f} s of CPU, '
              f'load {os.getloadavg()[0]:.1f}')
        out[name] = _closed_bag(tmp / name)
    shutil.rmtree(tmp)
    if reference:
        a, b = out['this'], out['reference']
        for key in ('metadata', 'channels', 'in_file', 'read', 'compression'):
            print(f'  {key}: {"same" if a[key] == b[key] else "DIFFERENT"}')
        return 0 if all(a[k] == b[k] for k in a) else 1
    return 0


PROFILE = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
  <participant profile_name="announce" is_default_profile="true"><rtps><builtin><discovery_config>
    <leaseAnnouncement><sec>0</sec><nanosec>{ns}</nanosec></leaseAnnouncement>
  </discovery_config></builtin></rtps></participant>
</profiles></dds>
"""


def discovery(tries: int, domain: int | None, lease_announcement_s: float | None) -> None:
    if lease_announcement_s is not None:   # Fast DDS 2.14 (Jazzy) reads FASTRTPS_DEFAULT_PROFILES_FILE
        profile = pathlib.Path(tempfile.mkdtemp()) / 'announce.xml'
        profile.write_text(PROFILE.format(ns=int(round(lease_announcement_s * 1e9))))
        os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)
    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import Header
    from domain_coordinator import domain_id
    with domain_id() as dom:
        os.environ['ROS_DOMAIN_ID'] = str(domain if domain is not None else dom)
        for k in range(tries):
            a = Context()
            rclpy.init(context=a)
            na = rclpy.create_node('first', context=a)
            pub = na.create_publisher(Header, 'discovery_test', 10)
            time.sleep(0.5)
            t0 = time.monotonic()
            b = Context()
            rclpy.init(context=b)
            nb = rclpy.create_node('second', context=b)
            nb.create_subscription(Header, 'discovery_test', lambda _m: None, 10)
            while pub.get_subscription_count() < 1 and time.monotonic() - t0 < 10.0:
                time.sleep(0.001)
            print(f'try {k}: matched after {time.monotonic() - t0:.3f} s')
            for node, ctx in ((nb, b), (na, a)):
                node.destroy_node()
                ctx.try_shutdown()


def plant_step(bag: str, steps: int) -> None:
    import dataclasses
    from aux_common.interfaces import VehicleSample
    from aux_common.messages import fill_plant_state
    from aux_common.road_bag import read_road_bag
    from aux_msgs.msg import PlantState
    from aux_plant.plant import Plant
    trace = read_road_bag(bag, with_fixes=False).trace
    names = [f.name for f in dataclasses.fields(VehicleSample) if hasattr(trace, f.name)]
    samples = [VehicleSample(**{n: bool(trace.fuel_injected[k]) if n == 'fuel_injected' else float(getattr(trace, n)[k])
                                for n in names}) for k in range(min(steps, len(trace)))]
    plant = Plant('electric')
    plant.reset(85.0, 0.55, float(trace.ambient_temp_degc[0]))
    t0 = time.perf_counter()
    for s in samples:
        fill_plant_state(PlantState(), plant.step(1.0, s, (0.4, 0.3, 0.2)))
    print(f'{len(samples)} plant steps with the PlantState fill: {(time.perf_counter() - t0) / len(samples) * 1e3:.3f} '
          f'ms each, load {os.getloadavg()[0]:.1f}')


class _PartTimer:
    """Wraps functions so that each call's CPU time is summed under a part's name."""

    def __init__(self):
        self.cpu_s, self.calls = {}, {}

    def wrap(self, name, func):
        clock = time.process_time
        self.cpu_s.setdefault(name, 0.0)
        self.calls.setdefault(name, 0)

        def timed(*args, **kwargs):
            t0 = clock()
            try:
                return func(*args, **kwargs)
            finally:
                self.cpu_s[name] += clock() - t0
                self.calls[name] += 1
        return timed

    def patch(self, owner, attr, name):
        if hasattr(owner, attr):
            setattr(owner, attr, self.wrap(name, getattr(owner, attr)))


def _node_messages(results_bag: str, steps: int):
    """(vehicle/state, controller/command) message pairs of a results bag, as rclpy messages, by stamp."""
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader
    from aux_msgs.msg import AuxCommand, VehicleState
    from aux_common.topics import relative
    types = {'vehicle/state': VehicleState, 'controller/command': AuxCommand}
    by_topic = {t: [] for t in types}
    with Reader(pathlib.Path(results_bag)) as r:
        conns = [c for c in r.connections if relative(c.topic) in types]
        missing = sorted(set(types) - {relative(c.topic) for c in conns})
        if missing:
            raise SystemExit(f'fixed_costs: {results_bag}: no {" or ".join(missing)} messages (a results bag of '
                             'a lockstep run has both)')
        for c, _, raw in r.messages(connections=conns):
            by_topic[relative(c.topic)].append(deserialize_message(bytes(raw), types[relative(c.topic)]))
    stamp = lambda m: m.header.stamp.sec * 10**9 + m.header.stamp.nanosec  # noqa: E731
    commands = {stamp(m): m for m in by_topic['controller/command']}
    states = sorted(by_topic['vehicle/state'], key=stamp)[:steps]
    # lockstep: the vehicle state of t_k, then the command the controller sent for t_k
    return [(m, commands.get(stamp(m))) for m in states]


def _dump_messages(published, dump: str, against: str | None) -> None:
    """
    The CDR bytes of every plant/state and plant/external_variables message, in order, pickled to dump.
    Serialized by rclpy, then read and written again by rosbags: the padding bytes rclpy leaves as they
    were in memory are zero, every field's bytes as rclpy wrote them. With against: compared with its.
    """
    import pickle
    from rclpy.serialization import serialize_message
    from aux_common.bagio import typestore
    store = typestore()
    kinds = {'PlantState': 'aux_msgs/msg/PlantState', 'ExternalVariables': 'aux_msgs/msg/ExternalVariables'}
    canonical = []
    for m in published:
        kind = kinds[type(m).__name__]
        canonical.append((kind, bytes(store.serialize_cdr(store.deserialize_cdr(serialize_message(m), kind), kind))))
    with open(dump, 'wb') as f:
        pickle.dump(canonical, f)
    print(f'{len(canonical)} messages written to {dump}')
    if against:
        with open(against, 'rb') as f:
            other = pickle.load(f)
        differ = sum(a != b for a, b in zip(canonical, other)) + abs(len(canonical) - len(other))
        print(f'against {against} ({len(other)} messages): {differ} differ')


def plant_node(results_bag: str, steps: int, passes: int, split: bool, dump: str | None,
               against: str | None) -> None:
    import rclpy
    from rclpy.parameter import Parameter
    from aux_plant import plant_node as node_module
    pairs = _node_messages(results_bag, steps)
    timer = _PartTimer()
    rclpy.init()

    published = []

    def one_pass(split_pass, keep=False):
        node = node_module.PlantNode(parameter_overrides=[Parameter('drive_variant', value='electric'),
                                                          Parameter('lockstep', value=True),
                                                          Parameter('initial_coolant_temp_degc', value=85.0),
                                                          Parameter('initial_soc', value=0.55)])
        for pub in (node.state_pub, node.ext_pub, node.diag_pub):
            pub.publish = lambda _msg: None
        if keep:
            node.state_pub.publish = node.ext_pub.publish = published.append
        node.count_publishers = lambda _topic: 0     # no controller to wait for: every step goes ahead
        if split_pass:
            node._check_command = timer.wrap('command checks (check_command)', node._check_command)
            timer.patch(node.plant, 'step', 'Plant.step (all of it, with one check_command)')
            timer.patch(node.plant.cooling, 'step_with_outputs', '  CasADi step with outputs')
            timer.patch(node.plant.electrical, 'step', '  electrical step')
            timer.patch(node.plant, '_output', '  PlantOutput')
            timer.patch(node_module, 'vehicle_sample', 'vehicle sample from the message')
            timer.patch(node_module, 'fill_plant_state', 'PlantState fill')
            if hasattr(node, '_node_step'):
                timer.patch(node._node_step, 'plant_state_values', 'PlantState values')
        c0 = time.process_time()
        for vehicle, command in pairs:
            node.on_vehicle(vehicle)
            if command is not None:
                node.on_command(command)
        cpu = time.process_time() - c0
        node.destroy_node()
        return cpu

    try:
        for k in range(passes):
            cpu = one_pass(False)
            print(f'pass {k}: {len(pairs)} vehicle states and commands through the plant node: '
                  f'{cpu / len(pairs) * 1e3:.4f} ms of CPU per step, load {os.getloadavg()[0]:.2f}')
        if dump:
            one_pass(False, keep=True)
            _dump_messages(published, dump, against)
        if split:   # last: the module's functions stay wrapped
            cpu = one_pass(True)
            print(f'with the parts timed (wrappers add to it): {cpu / len(pairs) * 1e3:.4f} ms per step')
            for name, cpu_s in timer.cpu_s.items():
                if timer.calls[name]:
                    print(f'  {name:50s} {cpu_s / len(pairs) * 1e3:.4f} ms per step, '
                          f'{timer.calls[name] / len(pairs):.1f} calls per step')
    finally:
        rclpy.try_shutdown()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    sub = parser.add_subparsers(dest='what', required=True)
    p = sub.add_parser('construct')
    p.add_argument('node', choices=['plant', 'predictor', 'rule_based', 'optimal', 'recorder', 'player'])
    p.add_argument('--bag', default='bags/koblenz_trier')
    p = sub.add_parser('close')
    p.add_argument('bag', help='a results bag whose messages are written again')
    p.add_argument('--segments', type=int, default=40)
    p.add_argument('--reference', help='another version of aux_common/bagio.py to close the same bag with')
    p.add_argument('--shuffle', action='store_true', help='arrival order shuffled across segments')
    p = sub.add_parser('discovery')
    p.add_argument('--tries', type=int, default=10)
    p.add_argument('--domain', type=int, help='ROS domain (default: a free one)')
    p.add_argument('--lease-announcement-s', type=float,
                   help='a Fast DDS profile with this participant announcement period (below 1 s) [s]')
    p = sub.add_parser('plant-step')
    p.add_argument('--bag', default='bags/koblenz_trier')
    p.add_argument('--steps', type=int, default=3000)
    p = sub.add_parser('plant-node')
    p.add_argument('bag', help='a results bag of a lockstep run (its vehicle/state and controller/command)')
    p.add_argument('--steps', type=int, default=100000)
    p.add_argument('--passes', type=int, default=1, help='passes over the messages, each with a new node')
    p.add_argument('--split', action='store_true', help='then one pass with the parts timed')
    p.add_argument('--dump', help='then one pass that writes the published messages (CDR, pickled) to this file')
    p.add_argument('--against', help='with --dump: an earlier dump to compare the messages with')
    args = parser.parse_args(argv)
    bag = getattr(args, 'bag', None)
    if bag is not None and not (pathlib.Path(bag) / 'metadata.yaml').is_file():
        print(f'fixed_costs: {bag}: not a rosbag2 bag (no metadata.yaml)', file=sys.stderr)
        return 2
    if args.what == 'construct':
        construct(args.node, args.bag)
    elif args.what == 'close':
        if args.segments < 1:
            print(f'fixed_costs: --segments must be at least 1, got {args.segments}', file=sys.stderr)
            return 2
        return close(args.bag, args.segments, args.reference, args.shuffle)
    elif args.what == 'discovery':
        if args.lease_announcement_s is not None and not 0.0 < args.lease_announcement_s < 1.0:
            print(f'fixed_costs: --lease-announcement-s must be in (0, 1), got {args.lease_announcement_s}',
                  file=sys.stderr)
            return 2
        discovery(args.tries, args.domain, args.lease_announcement_s)
    elif args.what == 'plant-node':
        if args.steps < 1 or args.passes < 1:
            print(f'fixed_costs: --steps and --passes must be at least 1, got {args.steps} and {args.passes}',
                  file=sys.stderr)
            return 2
        plant_node(args.bag, args.steps, args.passes, args.split, args.dump, args.against)
    else:
        plant_step(args.bag, args.steps)
    return 0


if __name__ == '__main__':
    sys.exit(main())
