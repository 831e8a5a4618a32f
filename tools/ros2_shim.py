#!/usr/bin/env python3
# AUX-STACK-ROS2-SHIM: this file is the aux-stack stand-in for ros2cli (installed only when no real
# ros2cli is present; the set-up removes it again when one appears).
"""
A minimal `ros2` for machines with ROS 2 Jazzy from PyPI, where ros2cli cannot be installed.

It implements `ros2 run` as ros2cli's ros2run resolves it: the package prefix from the ament index
(AMENT_PREFIX_PATH, `share/ament_index/resource_index/packages/<pkg>`), then the executable file
named exactly `<exe>` under `<prefix>/lib/<pkg>/`, run with the remaining arguments passed through.
The child stays in the caller's process group (a terminal's foreground group: gdb, pdb and input()
work); signals sent to this process alone are forwarded once, and the child's exit status is
returned as ros2cli does. `ros2 pkg prefix|executables`, `ros2 node list|info`,
`ros2 topic list|info|echo|hz`, `ros2 param list|get|set|dump` (rclpy's graph and parameter
services) and `ros2 bag info` (rosbags) answer in ros2cli's shape; `ros2 bag play|record` run the
project's player and recorder. Any other verb: "not available in this stand-in", exit 1.
"""
import argparse
import os
import shlex
import signal
import subprocess
import sys

from ament_index_python.packages import get_package_prefix, get_packages_with_prefixes, PackageNotFoundError

SHIM_NOTE = ('This is the aux-stack `ros2` stand-in, not ros2cli: ros2cli is not installable from PyPI. '
             'It provides `ros2 run` (resolved exactly as ros2cli does: ament index, lib/<pkg>/<exe>), '
             '`ros2 pkg prefix|executables`, `ros2 node list|info`, `ros2 topic list|info|echo|hz`, '
             '`ros2 param list|get|set|dump` and `ros2 bag info|play|record` (play and record through the '
             "project's player and recorder). On a full ROS 2 Jazzy install the real ros2 is used instead "
             'and this stand-in is not installed.')


def executables_of(package):
    prefix = get_package_prefix(package)
    libdir = os.path.join(prefix, 'lib', package)
    if not os.path.isdir(libdir):
        return prefix, []
    names = sorted(n for n in os.listdir(libdir)
                   if os.path.isfile(os.path.join(libdir, n)) and os.access(os.path.join(libdir, n), os.X_OK))
    return prefix, names


def _die_with_parent():
    """In the child before exec: SIGKILL when this shim dies (prctl PR_SET_PDEATHSIG, Linux only)."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


FORWARDED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT)
SI_KERNEL = 0x80   # si_code of a signal the kernel sent: the terminal's Ctrl-C / Ctrl-\ to its foreground group


def _child_setup():
    """In the child before exec: the shim's signal mask undone, and SIGKILL when the shim dies."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, (*FORWARDED, signal.SIGCHLD))
    _die_with_parent()


def cmd_run(args):
    try:
        prefix, names = executables_of(args.package_name)
    except (PackageNotFoundError, ValueError):
        return f"Package '{args.package_name}' not found"
    if args.executable_name not in names:
        return 'No executable found'
    path = os.path.join(prefix, 'lib', args.package_name, args.executable_name)
    cmd = [path] + list(args.argv)
    if args.prefix:
        cmd = shlex.split(args.prefix) + cmd      # as ros2cli: `--prefix 'env "FOO=a b"'` is two words
    # The child stays in this process group, the terminal's foreground group when run from a shell: it
    # may read the terminal (gdb, pdb, input()) and gets the terminal's Ctrl-C itself, as under ros2cli.
    # Signals sent to this process alone (kill PID, a test harness, run_graph) are forwarded once; one
    # the terminal sent to the whole group (si_code SI_KERNEL) is not, or the child would see it twice.
    # The child dies with this process (Linux: the parent-death signal), so it is never orphaned.
    signal.pthread_sigmask(signal.SIG_BLOCK, (*FORWARDED, signal.SIGCHLD))
    child = subprocess.Popen(cmd, preexec_fn=_child_setup)
    while child.poll() is None:
        info = signal.sigwaitinfo((*FORWARDED, signal.SIGCHLD))
        if info.si_signo == signal.SIGCHLD or info.si_code == SI_KERNEL:
            continue
        try:
            child.send_signal(info.si_signo)
        except ProcessLookupError:
            pass
    rc = child.wait()
    if rc != 0:
        if rc < 0 and -rc in signal.valid_signals():
            print(signal.strsignal(-rc))
        else:
            print(f'The process has failed with exit code {rc}')
    return rc


def cmd_pkg(args):
    if args.pkg_verb == 'prefix':
        try:
            print(get_package_prefix(args.package_name))
        except (PackageNotFoundError, ValueError):
            return 'Package not found'
        return 0
    if args.pkg_verb == 'executables':
        packages = [args.package_name] if args.package_name else sorted(get_packages_with_prefixes())
        for pkg in packages:
            try:
                _, names = executables_of(pkg)
            except (PackageNotFoundError, ValueError):
                return 'Package not found'
            for name in names:
                print(pkg, name)
        return 0
    return f'ros2 pkg {args.pkg_verb}: not provided by this shim. {SHIM_NOTE}'


# ------------------------------------------------------------------------------------------------
# Graph, parameter and bag verbs, on rclpy's graph and parameter APIs and rosbags, with ros2cli's
# arguments and output shape for what is supported.

NOT_AVAILABLE = 'not available in this stand-in (ros2cli is not installable from PyPI)'


class _Graph:
    """An rclpy context with one hidden node (as ros2cli's, its name starts with an underscore)."""

    def __enter__(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f'_ros2cli_stand_in_{os.getpid()}', context=self.context,
                                      start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        return self

    def discover(self, seconds=1.0):
        """Spin a little so discovery fills the graph cache (ros2cli's daemon-less wait)."""
        import time
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def nodes(self, include_hidden=False):
        names = []
        for name, ns in self.node.get_node_names_and_namespaces():
            if not include_hidden and name.startswith('_'):
                continue
            names.append(ns.rstrip('/') + '/' + name)
        return sorted(set(names))

    def find_node(self, full, wait_s=3.0):
        """(name, namespace) of a node by its full name, waiting up to wait_s for discovery; None if absent."""
        import time
        full = full if full.startswith('/') else '/' + full
        end = time.monotonic() + wait_s
        while True:
            for name, ns in self.node.get_node_names_and_namespaces():
                if ns.rstrip('/') + '/' + name == full:
                    return name, ns
            if time.monotonic() > end:
                return None
            self.discover(0.1)

    def __exit__(self, *exc):
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
        return False


def _qualify(topic):
    return topic if topic.startswith('/') else '/' + topic


def cmd_node(args):
    with _Graph() as g:
        g.discover(args.spin_time)
        if args.node_verb == 'list':
            names = g.nodes(args.all)
            if args.count_nodes:
                print(len(names))
            else:
                print('\n'.join(names)) if names else None
            return 0
        found = g.find_node(args.node_name)
        if found is None:
            return f"Unable to find node '{args.node_name}'"
        name, ns = found
        n = g.node
        print(_qualify(ns.rstrip('/') + '/' + name))
        sections = [('Subscribers', n.get_subscriber_names_and_types_by_node(name, ns)),
                    ('Publishers', n.get_publisher_names_and_types_by_node(name, ns)),
                    ('Service Servers', n.get_service_names_and_types_by_node(name, ns)),
                    ('Service Clients', n.get_client_names_and_types_by_node(name, ns)),
                    ('Action Servers', []), ('Action Clients', [])]
        for title, entries in sections:
            print(f'  {title}:')
            for topic, types in sorted(entries):
                print(f'    {topic}: {", ".join(types)}')
    return 0


def _message_class(type_name):
    import importlib
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def _to_plain(msg, no_arr=False):
    """A message as nested dicts and lists (the YAML ros2 topic echo prints)."""
    if hasattr(msg, 'get_fields_and_field_types'):
        return {f: _to_plain(getattr(msg, f), no_arr) for f in msg.get_fields_and_field_types()}
    if isinstance(msg, (bytes, bytearray)):
        msg = list(msg)
    if hasattr(msg, 'tolist'):
        msg = msg.tolist()
    if isinstance(msg, (list, tuple)):
        if no_arr:
            return f"'<sequence type: {len(msg)} elements>'"
        return [_to_plain(x, no_arr) for x in msg]
    return msg


def _yaml(data):
    import yaml
    return yaml.safe_dump(data, default_flow_style=False, sort_keys=False, allow_unicode=True).rstrip('\n')


def _topic_type(g, topic, wait_s=5.0):
    import time
    end = time.monotonic() + wait_s
    while True:
        for name, types in g.node.get_topic_names_and_types():
            if name == topic:
                return types[0]
        if time.monotonic() > end:
            return None
        g.discover(0.1)


def _matching_qos(g, topic):
    """The QoS that receives from every publisher of the topic (ros2cli's adaptive choice)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    infos = g.node.get_publishers_info_by_topic(topic)
    reliable = infos and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = infos and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(depth=10,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def cmd_topic(args):
    with _Graph() as g:
        g.discover(args.spin_time)
        if args.topic_verb == 'list':
            for name, types in sorted(g.node.get_topic_names_and_types()):
                print(f'{name} [{", ".join(types)}]' if args.show_types else name)
            return 0
        topic = _qualify(args.topic_name)
        if args.topic_verb == 'info':
            type_name = _topic_type(g, topic, 3.0)
            if type_name is None:
                return f"Unknown topic '{topic}'"
            print(f'Type: {type_name}')
            print(f'Publisher count: {g.node.count_publishers(topic)}')
            print(f'Subscription count: {g.node.count_subscribers(topic)}')
            return 0
        type_name = args.message_type or _topic_type(g, topic)
        if type_name is None:
            return f'Could not determine the type for the passed topic {topic}'
        try:
            cls = _message_class(type_name)
        except (ImportError, AttributeError, ValueError):
            return f'The passed message type is invalid: {type_name}'
        if args.topic_verb == 'echo':
            return _echo(g, topic, cls, args)
        return _hz(g, topic, cls, args)


def _echo(g, topic, cls, args):
    count = [0]
    limit = 1 if args.once else None

    def on_msg(msg):
        data = _to_plain(msg, args.no_arr)
        for part in (args.field.split('.') if args.field else []):
            data = data[part] if isinstance(data, dict) and part in data else None
        print(_yaml(data) if isinstance(data, (dict, list)) else data)
        print('---', flush=True)
        count[0] += 1

    g.node.create_subscription(cls, topic, on_msg, _matching_qos(g, topic))
    try:
        while limit is None or count[0] < limit:
            g.executor.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    return 0


def _hz(g, topic, cls, args):
    import statistics
    import time
    stamps = []
    last_print = [time.monotonic()]

    def on_msg(_msg):
        stamps.append(time.monotonic())
        del stamps[:-(args.window + 1)]

    g.node.create_subscription(cls, topic, on_msg, _matching_qos(g, topic))
    try:
        while True:
            g.executor.spin_once(timeout_sec=0.05)
            if time.monotonic() - last_print[0] >= 1.0:
                last_print[0] = time.monotonic()
                if len(stamps) < 2:
                    print('no new messages' if stamps else f'WARNING: topic [{topic}] does not appear to be '
                          'published yet', flush=True)
                    continue
                gaps = [b - a for a, b in zip(stamps, stamps[1:])]
                mean = statistics.fmean(gaps)
                print(f'average rate: {1.0 / mean:.3f}\n\tmin: {min(gaps):.3f}s max: {max(gaps):.3f}s '
                      f'std dev: {statistics.pstdev(gaps):.5f}s window: {len(stamps)}', flush=True)
    except KeyboardInterrupt:
        pass
    return 0


_PARAMETER_LABELS = {1: 'Boolean value is:', 2: 'Integer value is:', 3: 'Double value is:', 4: 'String value is:',
                     5: 'Byte values are:', 6: 'Boolean values are:', 7: 'Integer values are:',
                     8: 'Double values are:', 9: 'String values are:'}
_VALUE_FIELDS = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value', 5: 'byte_array_value',
                 6: 'bool_array_value', 7: 'integer_array_value', 8: 'double_array_value', 9: 'string_array_value'}


def _value(pv):
    value = getattr(pv, _VALUE_FIELDS[pv.type]) if pv.type in _VALUE_FIELDS else None
    return list(value) if pv.type >= 5 and value is not None else value


def _call(g, node_name, srv_name, srv_type, request, timeout_s=5.0):
    import time
    client = g.node.create_client(srv_type, _qualify(node_name).rstrip('/') + '/' + srv_name)
    if not client.wait_for_service(timeout_sec=timeout_s):
        return None
    future = client.call_async(request)
    end = time.monotonic() + timeout_s
    while not future.done() and time.monotonic() < end:
        g.executor.spin_once(timeout_sec=0.05)
    return future.result() if future.done() else None


def _parameter_value(text):
    """A command-line value as ros2 param set reads it (YAML: 1 is an integer, 1.0 a double, [a, b] a list)."""
    import yaml
    from rcl_interfaces.msg import ParameterType, ParameterValue
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    pv = ParameterValue()
    if isinstance(value, bool):
        pv.type, pv.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        pv.type, pv.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        pv.type, pv.double_value = ParameterType.PARAMETER_DOUBLE, value
    elif isinstance(value, list) and value and all(isinstance(v, bool) for v in value):
        pv.type, pv.bool_array_value = ParameterType.PARAMETER_BOOL_ARRAY, value
    elif isinstance(value, list) and value and all(isinstance(v, int) for v in value):
        pv.type, pv.integer_array_value = ParameterType.PARAMETER_INTEGER_ARRAY, value
    elif isinstance(value, list) and value and all(isinstance(v, float) for v in value):
        pv.type, pv.double_array_value = ParameterType.PARAMETER_DOUBLE_ARRAY, value
    elif isinstance(value, list) and value and all(isinstance(v, str) for v in value):
        pv.type, pv.string_array_value = ParameterType.PARAMETER_STRING_ARRAY, value
    else:
        pv.type, pv.string_value = ParameterType.PARAMETER_STRING, text
    return pv


def cmd_param(args):
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
    with _Graph() as g:
        g.discover(args.spin_time)
        targets = [args.node_name] if getattr(args, 'node_name', None) else g.nodes()
        if getattr(args, 'node_name', None) and g.find_node(args.node_name) is None:
            return 'Node not found'
        node = _qualify(targets[0]) if targets else ''
        if args.param_verb == 'list':
            for target in targets:
                resp = _call(g, target, 'list_parameters', ListParameters, ListParameters.Request())
                if resp is None:
                    print(f"Exception while calling service of node '{target}': timed out", file=sys.stderr)
                    continue
                print(f'{_qualify(target)}:')
                for name in sorted(resp.result.names):
                    print(f'  {name}')
            return 0
        if args.param_verb == 'get':
            resp = _call(g, node, 'get_parameters', GetParameters, GetParameters.Request(names=[args.parameter_name]))
            if resp is None:
                return f"Exception while calling service of node '{node}': timed out"
            pv = resp.values[0] if resp.values else None
            if pv is None or pv.type == 0:
                print('Parameter not set.')
                return 1
            print(f'{_PARAMETER_LABELS[pv.type]} {_value(pv)}')
            return 0
        if args.param_verb == 'set':
            request = SetParameters.Request(parameters=[Parameter(name=args.parameter_name,
                                                                  value=_parameter_value(args.value))])
            resp = _call(g, node, 'set_parameters', SetParameters, request)
            if resp is None:
                return f"Exception while calling service of node '{node}': timed out"
            result = resp.results[0]
            if result.successful:
                print('Set parameter successful' + (f': {result.reason}' if result.reason else ''))
                return 0
            print('Setting parameter failed' + (f': {result.reason}' if result.reason else ''), file=sys.stderr)
            return 1
        # dump
        listed = _call(g, node, 'list_parameters', ListParameters, ListParameters.Request())
        if listed is None:
            return f"Exception while calling service of node '{node}': timed out"
        names = sorted(listed.result.names)
        got = _call(g, node, 'get_parameters', GetParameters, GetParameters.Request(names=names))
        if got is None:
            return f"Exception while calling service of node '{node}': timed out"
        params = {}
        for name, pv in zip(names, got.values):
            params[name] = _value(pv)
        print(_yaml({node: {'ros__parameters': params}}))
        return 0


def _bag_info(path):
    import datetime
    from rosbags.rosbag2 import Reader
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # noqa: BLE001 - any reader error is one line naming the bag
        return f'Could not read metadata for {path}: {exc}'
    try:
        import pathlib
        import yaml
        bag = pathlib.Path(path)
        meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        files = list(meta.get('relative_file_paths') or [])
        size = sum((bag / f).stat().st_size for f in files if (bag / f).is_file())
        start = int(meta['starting_time']['nanoseconds_since_epoch'])
        end = start + int(meta['duration']['nanoseconds'])

        def stamp(ns):
            t = datetime.datetime.fromtimestamp(ns / 1e9)
            return f'{t.strftime("%b %e %Y %H:%M:%S")}.{int(ns % 1_000_000_000) // 1_000_000:03d} ({ns / 1e9:.9f})'

        unit = next((u for u, d in (('GiB', 2 ** 30), ('MiB', 2 ** 20), ('KiB', 2 ** 10)) if size >= d), 'B')
        div = {'GiB': 2 ** 30, 'MiB': 2 ** 20, 'KiB': 2 ** 10, 'B': 1}[unit]
        lines = ['', f'Files:             {files[0] if files else ""}']
        lines += [f'                   {f}' for f in files[1:]]
        lines += [f'Bag size:          {size / div:.1f} {unit}',
                  f'Storage id:        {meta.get("storage_identifier", "mcap")}',
                  f'ROS Distro:        {meta.get("ros_distro", "unknown")}',
                  f'Duration:          {(end - start) / 1e9:.9f}s',
                  f'Start:             {stamp(start)}',
                  f'End:               {stamp(end)}',
                  f'Messages:          {reader.message_count}']
        conns = sorted(reader.connections, key=lambda c: c.topic)
        for k, c in enumerate(conns):
            head = 'Topic information: ' if k == 0 else '                   '
            lines.append(f'{head}Topic: {c.topic} | Type: {c.msgtype} | Count: {c.msgcount} | '
                         f'Serialization Format: {c.ext.serialization_format}')
        if not conns:
            lines.append('Topic information: ')
        lines += ['Service:           0', 'Service information: ']
        print('\n'.join(lines))
    finally:
        reader.close()
    return 0


def cmd_bag(args, rest):
    if args.bag_verb == 'info':
        return _bag_info(args.bag_path)
    import argparse
    if args.bag_verb == 'play':
        # ros2 bag play BAG [--topics T ...] [-r RATE]: the project's player (it publishes /clock itself)
        p = argparse.ArgumentParser(prog='ros2 bag play', add_help=False)
        p.add_argument('-r', '--rate', type=float)
        known, passed = p.parse_known_args(rest)
        extra = (['--rate', str(known.rate)] if known.rate is not None else []) + passed
        return cmd_run(argparse.Namespace(prefix=None, package_name='aux_bringup', executable_name='play',
                                          argv=[args.bag_path, *extra]))
    # ros2 bag record [-o DIR] [TOPIC ...] [-a]: the project's recorder
    p = argparse.ArgumentParser(prog='ros2 bag record', add_help=False)
    p.add_argument('-o', '--output')
    p.add_argument('-a', '--all', action='store_true')
    p.add_argument('--topics', nargs='+', default=[])
    p.add_argument('topics_positional', nargs='*')
    known, passed = p.parse_known_args(rest)
    import time
    out = known.output or time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
    topics = known.topics_positional + known.topics
    extra = ['--topics', *topics] if topics and not known.all else []
    return cmd_run(argparse.Namespace(prefix=None, package_name='aux_bringup', executable_name='record',
                                      argv=['--output', out, *extra, *passed]))


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    known = {'run', 'pkg', 'node', 'topic', 'param', 'bag'}
    if argv and not argv[0].startswith('-') and argv[0] not in known:
        print(f"ros2 {argv[0]}: {NOT_AVAILABLE}; this one has: {', '.join(sorted(known))}", file=sys.stderr)
        return 1
    parser = argparse.ArgumentParser(prog='ros2', description=SHIM_NOTE)
    sub = parser.add_subparsers(dest='command', metavar='Commands')
    run = sub.add_parser('run', help='Run a package specific executable')
    run.add_argument('--prefix', help='Prefix command, which should go before the executable')
    run.add_argument('package_name', help='Name of the ROS package')
    run.add_argument('executable_name', help='Name of the executable')
    run.add_argument('argv', nargs=argparse.REMAINDER, help='Pass arbitrary arguments to the executable')
    pkg = sub.add_parser('pkg', help='Various package related sub-commands')
    pkg.add_argument('pkg_verb', choices=['prefix', 'executables'])
    pkg.add_argument('package_name', nargs='?')

    def verb(group, name, help_text):
        p = group.add_parser(name, help=help_text)
        p.add_argument('--spin-time', type=float, default=2.0,
                       help='Spin time in seconds to wait for discovery (default 2.0; no daemon here)')
        return p

    node = sub.add_parser('node', help='Various node related sub-commands').add_subparsers(dest='node_verb',
                                                                                           required=True)
    p = verb(node, 'list', 'Output a list of available nodes')
    p.add_argument('-a', '--all', action='store_true', help='Display all nodes even hidden ones')
    p.add_argument('-c', '--count-nodes', action='store_true', help='Only display the number of nodes discovered')
    verb(node, 'info', 'Output information about a node').add_argument('node_name')
    topic = sub.add_parser('topic', help='Various topic related sub-commands').add_subparsers(dest='topic_verb',
                                                                                              required=True)
    verb(topic, 'list', 'Output a list of available topics').add_argument(
        '-t', '--show-types', action='store_true', help='Additionally show the topic type')
    verb(topic, 'info', 'Print information about a topic').add_argument('topic_name')
    p = verb(topic, 'echo', 'Output messages from a topic')
    p.add_argument('topic_name')
    p.add_argument('message_type', nargs='?')
    p.add_argument('--once', action='store_true', help='Print the first message received and then exit')
    p.add_argument('--field', help='Echo a selected field of a message (a.b.c)')
    p.add_argument('--no-arr', action='store_true', help="Don't print array fields of messages")
    p = verb(topic, 'hz', 'Print the average receiving rate to screen')
    p.add_argument('topic_name')
    p.add_argument('message_type', nargs='?')
    p.add_argument('-w', '--window', type=int, default=10000, help='Window size, in # of messages (default 10000)')
    param = sub.add_parser('param', help='Various param related sub-commands').add_subparsers(dest='param_verb',
                                                                                              required=True)
    verb(param, 'list', 'Output a list of available parameters').add_argument('node_name', nargs='?')
    p = verb(param, 'get', 'Get parameter')
    p.add_argument('node_name')
    p.add_argument('parameter_name')
    p = verb(param, 'set', 'Set parameter')
    p.add_argument('node_name')
    p.add_argument('parameter_name')
    p.add_argument('value')
    verb(param, 'dump', 'Show all of the parameters of a node in a YAML file format').add_argument('node_name')
    bag = sub.add_parser('bag', help='Various rosbag related sub-commands').add_subparsers(dest='bag_verb',
                                                                                           required=True)
    bag.add_parser('info', help='Print information about a bag to the screen').add_argument('bag_path')
    bag.add_parser('play', help='Play back ROS data from a bag (the project player)').add_argument('bag_path')
    bag.add_parser('record', help='Record ROS data to a bag (the project recorder)')
    args, unknown = parser.parse_known_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    if args.command == 'run':
        args.argv = list(args.argv) + unknown
        return cmd_run(args)
    if args.command == 'bag' and args.bag_verb in ('play', 'record'):
        return cmd_bag(args, unknown)
    if unknown:
        parser.error(f'unrecognized arguments: {" ".join(unknown)}')
    return {'pkg': cmd_pkg, 'node': cmd_node, 'topic': cmd_topic, 'param': cmd_param, 'bag': cmd_bag_info}[
        args.command](args)


def cmd_bag_info(args):
    return _bag_info(args.bag_path)


if __name__ == '__main__':
    try:
        sys.exit(main())
    except BrokenPipeError:      # `ros2 topic echo ... | head`
        sys.exit(0)
