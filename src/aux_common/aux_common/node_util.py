"""
Shared plumbing of the nodes (rclpy): QoS by purpose, topic table, parameters, diagnostics, main().

Not pure computation: only node modules import this.
"""
from __future__ import annotations

import dataclasses
import importlib
import struct
import sys
from typing import Any, Callable, Sequence

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from aux_common.topics import GRAPH_TOPICS  # noqa: F401 - topic -> (type, latched), re-exported for the nodes
from aux_common.topics import TOPIC_QOS


def qos_profile(purpose: str) -> QoSProfile:
    """The rclpy QoSProfile of a purpose of aux_common.topics.QOS_PURPOSES (the bags record the same)."""
    from aux_common.topics import QOS_PURPOSES
    q = QOS_PURPOSES[purpose]
    return QoSProfile(depth=q['depth'], history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE if q['reliable'] else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if q['latched'] else DurabilityPolicy.VOLATILE)


# Latest value, late joiners get it (the route map).
QOS_LATCHED = qos_profile('latched')
# State and commands of a simulation that must be deterministic: reliable with a deep queue.
QOS_STREAM = qos_profile('stream')
# Predictions are large (a 600-step horizon is about 30 kB) and come every 10 s of sim time.
QOS_PREDICTION = qos_profile('prediction')
QOS_STATUS = qos_profile('status')


def topic_qos(topic: str) -> QoSProfile:
    """The QoS a graph topic is published with (aux_common.topics.TOPIC_QOS; relative or absolute name)."""
    name = topic if topic in TOPIC_QOS else topic.lstrip('/')
    return qos_profile(TOPIC_QOS.get(name, 'stream'))


# Types whose CDR payload starts with std_msgs/Header (stamp = int32 sec, uint32 nanosec after the
# 4-byte encapsulation header), and rosgraph_msgs/Clock, which starts with its time.
STAMPED_TYPES = {t for t, _ in GRAPH_TOPICS.values()} | {'sensor_msgs/msg/NavSatFix'}


def msg_class(msgtype: str):
    """The rclpy message class for 'pkg/msg/Type'."""
    pkg, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def stamp_from_cdr(raw: bytes) -> int | None:
    """Header stamp [ns] read from serialized bytes (little-endian CDR), or None."""
    if len(raw) < 12 or raw[1] not in (0x01, 0x03):
        return None
    sec, nsec = struct.unpack_from('<iI', raw, 4)
    return sec * 1_000_000_000 + nsec


def ns_to_time(t_ns: int):
    from builtin_interfaces.msg import Time
    return Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def time_to_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def diagnostic_array(node, name: str, level: int, message: str, values: dict | None = None):
    """A DiagnosticArray with one status (level: 0 OK, 1 WARN, 2 ERROR, 3 STALE)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    arr = DiagnosticArray()
    arr.header.stamp = node.get_clock().now().to_msg()
    status = DiagnosticStatus(level=bytes([level]), name=name, message=message, hardware_id=node.get_name())
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in (values or {}).items()]
    arr.status = [status]
    return arr


class DeferredWait:
    """
    A one-shot wall-clock wait, created once and re-armed per use.

    The lockstep nodes wait (bounded) for a message that is on its way every step. Creating and
    destroying a timer per step rebuilds the executor's entities every step; this keeps one timer,
    cancelled while idle, and reset() when armed (a new period recreates it, the parameter may change).
    """

    def __init__(self, node, callback):
        from rclpy.clock import Clock, ClockType
        self._node, self._callback = node, callback
        self._clock = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = None
        self.armed = False

    def arm(self, period_s: float) -> None:
        period_ns = max(int(round(period_s * 1e9)), 1)
        if self._timer is None or self._timer.timer_period_ns != period_ns:
            if self._timer is not None:
                self._node.destroy_timer(self._timer)
            self._timer = self._node.create_timer(period_ns / 1e9, self._fire, clock=self._clock, autostart=False)
        self._timer.reset()
        self.armed = True

    def disarm(self) -> None:
        if self.armed:
            self._timer.cancel()
        self.armed = False

    def _fire(self) -> None:
        was_armed = self.armed
        self.disarm()
        if was_armed:
            self._callback()


# The start of the warning a lockstep step logs when it goes on without its command or prediction
# (aux_bringup.graph counts these lines in the node logs).
LOCKSTEP_WENT_ON = 'lockstep: the step went on without'


class LockstepGate:
    """
    One item held back until what it waits for arrives, or a wall-clock wait runs out.

    In lockstep runs a node's step needs an input that is on its way (the plant: the command of the
    step's start; the controller: the prediction of a due solve). ``hold(item, wait_s)`` keeps the
    item and arms the wait; ``release()`` hands the held item to ``process`` (when the input has
    arrived, or before a newer item supersedes it); the expiry of the wait releases it too.
    """

    def __init__(self, node, process):
        self._process = process
        self._wait = DeferredWait(node, self.release)
        self.held = None

    def hold(self, item, wait_s: float) -> None:
        self.held = item
        self._wait.arm(wait_s)

    def release(self) -> None:
        """Process the held item now (nothing when none is held)."""
        item, self.held = self.held, None
        self._wait.disarm()
        if item is not None:
            self._process(*item)


def _message_stamp_ns(msg) -> int | None:
    """Header stamp [ns] of a message or its serialized bytes (Clock: its time; Header: itself), or None."""
    if isinstance(msg, (bytes, bytearray)):
        return stamp_from_cdr(msg)
    stamp = getattr(getattr(msg, 'header', None), 'stamp', None) or getattr(msg, 'clock', None) \
        or getattr(msg, 'stamp', None)
    return None if stamp is None else time_to_ns(stamp)


def install_hop_trace(node):
    """
    With AUX_HOP_TRACE=DIR: time every publish, callback and lockstep-gate wait of ``node``.

    Returns the aux_common.hop_trace.TraceBuffer, or None (and nothing wrapped) without the
    variable. Call after the node has made its publishers and subscriptions, before it spins.
    """
    import os
    directory = os.environ.get('AUX_HOP_TRACE')
    if not directory:
        return None
    from aux_common.hop_trace import TraceBuffer
    buf = TraceBuffer(node.get_name(), directory)
    clock, add = buf.clock, buf.add

    def traced_publish(publish, topic):
        def wrapper(msg):
            t0 = clock()
            publish(msg)
            add('pub', topic, _message_stamp_ns(msg), t0, clock())
        return wrapper

    def traced_callback(callback, topic):
        def wrapper(msg):
            t0 = clock()
            try:
                return callback(msg)
            finally:
                add('cb', topic, _message_stamp_ns(msg), t0, clock())
        return wrapper

    for pub in node.publishers:
        if not pub.topic_name.startswith('/rosout') and not pub.topic_name.startswith('/parameter_events'):
            pub.publish = traced_publish(pub.publish, pub.topic_name.lstrip('/'))
    for sub in node.subscriptions:
        if not sub.topic_name.startswith('/parameter_events'):
            sub.callback = traced_callback(sub.callback, sub.topic_name.lstrip('/'))
    gate = getattr(node, 'gate', None)
    if isinstance(gate, LockstepGate):
        hold, release, held_since = gate.hold, gate.release, {}

        def traced_hold(item, wait_s):
            held_since['t0'] = clock()
            hold(item, wait_s)

        def traced_release():
            if gate.held is not None:
                add('gate', '', gate.held[-1], held_since.get('t0', clock()), clock())
            release()
        gate.hold, gate.release = traced_hold, traced_release
        gate._wait._callback = traced_release
    node.hop_trace = buf
    return buf


def startup_mark(label: str) -> None:
    """
    With AUX_STARTUP_TRACE set: one line '[startup] LABEL WALL_S' on stderr (bench/graph_startup.py reads them).

    The wall time (time.time(), as the ROS log stamps), so the marks of all processes compare.
    """
    import os
    if os.environ.get('AUX_STARTUP_TRACE'):
        import time
        print(f'[startup] {label} {time.time():.4f}', file=sys.stderr, flush=True)


def executor_choice() -> str:
    """AUX_EXECUTOR: 'events' (the default) or 'single'; another value is a ParameterError."""
    import os
    choice = os.environ.get('AUX_EXECUTOR', 'events')
    if choice not in ('events', 'single'):
        raise ParameterError(f'AUX_EXECUTOR={choice!r}: must be events or single')
    return choice


def make_executor():
    """
    The EventsExecutor of rclpy (experimental in Jazzy); AUX_EXECUTOR=single selects the SingleThreadedExecutor.

    The SingleThreadedExecutor rebuilds its wait set in Python at every spin_once: in a lockstep run
    a hop from a publish to the callback in the next process took 2.5-3.5 ms with it and under 1.5 ms
    with the EventsExecutor, which plays a rule_based graph run in a third of the wall time with the
    same results bag (doc/architecture.md, "Timing of a step"). The default since the whole test
    suite passed with it and the failures once seen with it were explained (doc/sources.md,
    "Executors"). Where rclpy has no EventsExecutor, the SingleThreadedExecutor.
    """
    if executor_choice() == 'events':
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:
            pass
    return SingleThreadedExecutor()


def run(node_factory, args=None) -> int:
    """
    The Jazzy form of main(): init, spin, clean shutdown on Ctrl-C / SIGTERM / external shutdown.

    Ctrl-C and SIGTERM only set a flag that ends the spin between two callbacks; rclpy's own signal
    handlers are off. They raised KeyboardInterrupt wherever the node happened to be - once inside
    the recorder's flush, half-way through closing a bag segment, which then could not be closed
    (CI) - and shut the context down under a running executor (an RCLError on its wait set). A second
    signal while a long callback still runs interrupts it at once (KeyboardInterrupt).
    """
    import os
    import signal
    from rclpy.signals import SignalHandlerOptions
    startup_mark('imported')
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop_requests: list[int] = []

    def request_stop(signum, _frame):
        if stop_requests:
            raise KeyboardInterrupt
        stop_requests.append(signum)

    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = None
    executor = None
    rc = 0
    try:
        try:
            node = node_factory()
            startup_mark('constructed')
            declare_startup_parameters(node)
            check_parameter_names(node)
            executor = make_executor()
            wanted = reader_counts(node.get_parameter('wait_for_subscribers').value,
                                   f'{node.get_name()}: parameter wait_for_subscribers')
            wait_for_readers(node, wanted, node.get_parameter('wait_for_subscribers_timeout_s').value,
                             stop=lambda: bool(stop_requests))
            startup_mark('matched')
        except ParameterError as exc:
            print(str(exc), file=sys.stderr, flush=True)
            return 2
        install_hop_trace(node)
        executor.add_node(node)

        def spin():
            while not stop_requests and rclpy.ok():
                executor.spin_once(timeout_sec=0.1)

        profile_dir = os.environ.get('AUX_PROFILE_DIR')
        if profile_dir:  # developer aid: cProfile of the spin, one file per node
            import cProfile
            prof = cProfile.Profile()
            try:
                prof.runcall(spin)
            finally:
                prof.dump_stats(os.path.join(profile_dir, f'{node.get_name()}.prof'))
        else:
            spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        # The context was shut down under the executor (an external shutdown): a clean stop, not a
        # failure. Anything else is re-raised.
        if rclpy.ok():
            raise
    except SystemExit as exc:
        rc = int(exc.code or 0)
    finally:
        try:
            if executor is not None:
                # its callbacks end before the node's own close and destroy_node (bounded wait)
                executor.shutdown(timeout_sec=1.0)
            if node is not None:
                closer = getattr(node, 'close', None)
                if closer is not None:
                    closer()
                node.destroy_node()
        finally:
            rclpy.try_shutdown()
            if node is not None and getattr(node, 'hop_trace', None) is not None:
                node.hop_trace.write(os.getpid())
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    return rc


# ------------------------------------------------------------------------------------------------
# Parameters: declared once from a table of specs, each with a descriptor (unit, range, allowed
# values, read-only); bad values and unknown names end the node with one line; runtime changes are
# validated by the node and applied after rclpy has taken them.

class ParameterError(Exception):
    """A parameter value or name the node cannot start with; the message is the one line to print."""


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """
    One ROS parameter of a node: name, default, meaning and what values it takes.

    ``unit`` goes first in the description ('[s] ...'); ``value_range`` (inclusive) becomes the
    descriptor's FloatingPointRange or IntegerRange; ``choices`` lists the allowed strings of an
    enumeration (checked at start and on every change); ``read_only`` where a change cannot take effect
    (it changes what was built at start).
    """

    name: str
    default: Any
    description: str
    unit: str = ''
    value_range: tuple[float, float] | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False

    def text(self) -> str:
        text = f'[{self.unit}] {self.description}' if self.unit else self.description
        if self.choices:
            text += f' (one of: {", ".join(self.choices)})'
        return text

    def descriptor(self):
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
        kw = {'description': self.text(), 'read_only': self.read_only}
        if self.choices:
            kw['additional_constraints'] = f'one of: {", ".join(self.choices)}'
        if self.value_range is not None:
            lo, hi = self.value_range
            if isinstance(self.default, bool) or not isinstance(self.default, (int, float)):
                raise TypeError(f'parameter {self.name}: a range needs a numeric default')
            if isinstance(self.default, int):
                kw['integer_range'] = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
            else:
                kw['floating_point_range'] = [FloatingPointRange(from_value=float(lo), to_value=float(hi))]
            kw['additional_constraints'] = f'{_number(lo)} to {_number(hi)}'
        return ParameterDescriptor(**kw)

    def allowed(self) -> str:
        """What values the parameter takes, in words (the error messages and --help use it)."""
        unit = f' {self.unit}' if self.unit and self.unit != '-' else ''
        d = self.default
        if isinstance(d, bool):
            return 'true or false'
        if self.choices:
            return 'one of ' + ', '.join(self.choices)
        if isinstance(d, int):
            kind = 'an integer'
        elif isinstance(d, float):
            kind = 'a floating-point number (with a decimal point)'
        elif isinstance(d, str):
            return 'a string'
        else:
            return 'a list of strings'
        if self.value_range is not None:
            return f'{kind} in [{_number(self.value_range[0])}, {_number(self.value_range[1])}]{unit}'
        return kind + unit

    def check(self, value) -> str:
        """Why ``value`` is refused ('' when it is allowed): the choices; rclpy checks types and ranges."""
        if self.choices and value not in self.choices:
            return f'must be {self.allowed()}'
        return ''


def _number(x) -> str:
    return repr(float(x)) if isinstance(x, float) else str(x)


def _value_text(value) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(map(_value_text, value)) + ']'
    return str(value).lower() if isinstance(value, bool) else str(value)


def parameter_overrides(node) -> dict:
    """
    The values given to this node with -p or --params-file, by name.

    rclpy keeps them in ``Node._parameter_overrides`` (Jazzy); an override of a name the node never
    declares is silently ignored by rclpy, so the nodes compare these names with what they declared.
    """
    return {name: p.value for name, p in getattr(node, '_parameter_overrides', {}).items()}


def declare_parameters(node, specs: Sequence[ParamSpec]) -> None:
    """
    Declare every spec; a bad value given on the command line or in a params file is a ParameterError.

    The message names the node, the parameter, the value and what values are allowed.
    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    given = parameter_overrides(node)
    for spec in specs:
        try:
            node.declare_parameter(spec.name, spec.default, spec.descriptor())
        except (InvalidParameterTypeException, InvalidParameterValueException):
            raise ParameterError(f'{node.get_name()}: parameter {spec.name}:={_value_text(given.get(spec.name))} '
                                 f'refused: must be {spec.allowed()}') from None
        reason = spec.check(node.get_parameter(spec.name).value)
        if reason:
            value = node.get_parameter(spec.name).value
            raise ParameterError(f'{node.get_name()}: parameter {spec.name}:={_value_text(value)} refused: {reason}')


def check_parameter_names(node) -> None:
    """Raise a ParameterError naming the parameters given (-p, --params-file) that the node does not declare."""
    unknown = sorted(name for name in parameter_overrides(node) if not node.has_parameter(name))
    if unknown:
        import difflib
        declared = list(node._parameters)
        hints = []
        for name in unknown:
            close = difflib.get_close_matches(name, declared, n=1)
            hints.append(f'{name} (did you mean {close[0]}?)' if close else name)
        raise ParameterError(f'{node.get_name()}: unknown parameter(s) {", ".join(hints)}; '
                             f'`ros2 run <pkg> <exe> --help` lists the declared ones')


def on_parameter_change(node, specs: Sequence[ParamSpec], validate: Callable[[dict], str] | None = None,
                        apply: Callable[[dict], None] | None = None) -> None:
    """
    Runtime changes (ros2 param set): checked, then applied once rclpy has stored them.

    rclpy refuses read-only parameters, wrong types and values outside the ranges itself; here the
    enumerations are checked, then ``validate({name: new value})`` may refuse with a reason (a non-empty
    string); after a successful set ``apply({name: value})`` makes the change take effect.
    """
    from rcl_interfaces.msg import SetParametersResult
    by_name = {s.name: s for s in specs}

    def on_set(params):
        changes = {p.name: p.value for p in params}
        for name, value in changes.items():
            spec = by_name.get(name)
            reason = spec.check(value) if spec is not None else ''
            if reason:
                return SetParametersResult(successful=False, reason=f'{name}: {reason}')
        reason = validate(changes) if validate is not None else ''
        return SetParametersResult(successful=not reason, reason=reason)

    node.add_on_set_parameters_callback(on_set)
    if apply is not None:
        node.add_post_set_parameters_callback(lambda params: apply({p.name: p.value for p in params}))


def parameters_help(specs: Sequence[ParamSpec]) -> str:
    """The parameters as --help lists them: name, default, allowed values, read-only, meaning."""
    lines = ['parameters (--ros-args -p NAME:=VALUE or --params-file FILE; ros2 param set for the changeable ones):']
    for s in specs:
        flag = ', read-only' if s.read_only else ''
        lines.append(f'  {s.name} (default {_value_text(s.default)}; {s.allowed()}{flag})')
        lines.append(f'      {s.text()}')
    return '\n'.join(lines)


FAULT_PARAMETERS = (
    ParamSpec('fault_drop_probability', 0.0, 'fault injection: probability of dropping an incoming message on '
              'fault_drop_topics', '-', (0.0, 1.0), read_only=True),
    ParamSpec('fault_drop_topics', ['none'], 'fault injection: subscribed topics whose messages may be dropped',
              read_only=True),
    ParamSpec('fault_drop_seed', 0, 'fault injection: seed of the drop generator', '', (0, 2 ** 31 - 1),
              read_only=True),
)


STARTUP_PARAMETERS = (
    ParamSpec('wait_for_subscribers', ['none'], 'before the node handles any message, wait until these of its '
              'topics have this many matched subscribers, as TOPIC=COUNT (graph runs: what it publishes first is not '
              'lost to a reader DDS has not matched yet); none: start at once', read_only=True),
    ParamSpec('wait_for_subscribers_timeout_s', 60.0, 'wall time to wait for them; then the node starts anyway, '
              'with a warning naming the topics short of subscribers', 's', (0.0, 3600.0), read_only=True),
)


def declare_startup_parameters(node) -> None:
    """Declare STARTUP_PARAMETERS unless the node has (run() reads them for every node)."""
    if not node.has_parameter(STARTUP_PARAMETERS[0].name):
        declare_parameters(node, STARTUP_PARAMETERS)


def reader_counts(entries: Sequence[str], where: str) -> dict[str, int]:
    """{topic: count} from TOPIC=COUNT entries ('none' or nothing: {}); a malformed entry is a ParameterError."""
    out: dict[str, int] = {}
    for entry in entries:
        if entry in ('', 'none'):
            continue
        topic, sep, count = entry.rpartition('=')
        try:
            n = int(count)
        except ValueError:
            n = -1
        if not sep or not topic or n < 1:
            raise ParameterError(f'{where}: {entry!r} is not TOPIC=COUNT with COUNT a whole number >= 1 '
                                 f'(e.g. plant/state=3)')
        out[topic] = n
    return out


def wait_for_readers(node, wanted: dict[str, int], timeout_s: float, stop: Callable[[], bool] = lambda: False,
                     poll_s: float = 0.01) -> dict[str, tuple[int, int]]:
    """
    Wait, at most ``timeout_s``, until the node's publishers of each topic have the wanted matched subscriptions.

    No spinning: DDS matches in its own threads. A reliable writer keeps a sample until every reader it
    has matched acknowledges it, so a message published after this is not lost to those readers.
    Returns the topics still short, {topic: (have, want)}, after a warning naming them; a topic the
    node does not publish is a ParameterError.
    """
    import time
    pubs = {}
    for topic in wanted:
        name = node.resolve_topic_name(topic)
        pubs[topic] = [p for p in node.publishers if p.topic_name == name]
        if not pubs[topic]:
            mine = sorted({p.topic_name for p in node.publishers})
            raise ParameterError(f'{node.get_name()}: wait_for_subscribers names {topic}, which the node does not '
                                 f'publish (it publishes {", ".join(mine) or "nothing"})')
    deadline = time.monotonic() + timeout_s
    while True:
        have = {t: sum(p.get_subscription_count() for p in ps) for t, ps in pubs.items()}
        short = {t: (have[t], wanted[t]) for t in pubs if have[t] < wanted[t]}
        if not short or stop() or time.monotonic() >= deadline:
            break
        time.sleep(poll_s)
    if short and not stop():
        text = ', '.join(f'{t} {h} of {w}' for t, (h, w) in short.items())
        node.get_logger().warning(f'starting with too few subscribers after {timeout_s:.1f} s: {text}')
    return short


def declare_fault_parameters(node) -> None:
    """
    Fault injection for tests of the running graph: drop incoming messages at random.

    fault_drop_probability (0..1) applies to the topics listed in fault_drop_topics; the drops are
    drawn from a generator seeded with fault_drop_seed, so a run can be repeated.
    """
    import random
    declare_parameters(node, FAULT_PARAMETERS)
    declare_startup_parameters(node)   # so a node that checks its names in its constructor knows them
    node._fault_rng = random.Random(node.get_parameter('fault_drop_seed').value)
    node.dropped_messages = 0


def lossy(node, topic: str, callback):
    """callback, or a wrapper dropping messages as the node's fault parameters say."""
    p = node.get_parameter('fault_drop_probability').value
    if p <= 0.0 or topic not in node.get_parameter('fault_drop_topics').value:
        return callback

    def maybe(msg):
        if node._fault_rng.random() < p:
            node.dropped_messages += 1
            return None
        return callback(msg)
    return maybe


def node_main(node_class, prog: str, doc: str, argv=None, parameters: Sequence[ParamSpec] = ()) -> int:
    """
    The main() of a node executable: `--help` describes the node and lists its parameters; otherwise the node runs.

    It runs until Ctrl-C / SIGTERM. A bad parameter value or an unknown parameter name ends it with one
    line on stderr and exit code 2.
    """
    import argparse
    argv = rclpy.utilities.remove_ros_args(sys.argv if argv is None else argv)[1:]
    from aux_common.cli import plain
    parser = argparse.ArgumentParser(prog=prog, description=plain(doc),
                                     usage=f'{prog} [-h] [--ros-args [-p NAME:=VALUE ...] [--params-file FILE]]',
                                     epilog=parameters_help(tuple(parameters) + STARTUP_PARAMETERS),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.parse_args(argv)
    return run(node_class)
