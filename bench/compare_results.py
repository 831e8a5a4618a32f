"""
Whether two results bags hold the same messages, per topic, and the energy of each.

Per topic the count and how many messages differ in their log time or any field's value
(deserialized, NaN equal to NaN; the serialized bytes can differ in CDR alignment padding alone),
in log-time order.

    python bench/compare_results.py results/a/rule_based_oracle results/b/rule_based_oracle
    python bench/compare_results.py A B --cdr plant/state --cdr plant/external_variables

`--cdr TOPIC`: also that topic's CDR bytes, message by message in log-time order, as stored and as
rosbags writes the message again (the same bytes with the alignment padding zero).
"""
from __future__ import annotations

import argparse
import pathlib
import sys


def messages(path) -> dict[str, list[tuple[int, object]]]:
    from aux_common.bagio import read_messages, typestore
    store = typestore()
    out: dict[str, list] = {}
    for topic, t_ns, msg in read_messages(path):
        out.setdefault(topic, []).append((t_ns, msg))
    # messages of one log time (the nodes' /diagnostics) in the order of their values' bytes, whatever
    # order they arrived in
    split: dict[str, list] = {}
    for topic, v in out.items():
        for t_ns, msg in sorted(v, key=lambda m: (m[0], bytes(store.serialize_cdr(m[1], m[1].__msgtype__)))):
            # /diagnostics per node (its hardware_id), as each node's repeat separately
            key = f'{topic} {msg.status[0].hardware_id}' if topic == '/diagnostics' and msg.status else topic
            split.setdefault(key, []).append((t_ns, msg))
    return split


def same(x, y) -> bool:
    """Equal values, recursively through messages, lists and arrays; NaN equals NaN."""
    import numpy as np
    if hasattr(x, '__dataclass_fields__'):
        # each bag's reader makes its own classes from the definitions stored in it: the same type by name
        return (getattr(x, '__msgtype__', None) == getattr(y, '__msgtype__', False)
                and list(x.__dataclass_fields__) == list(getattr(y, '__dataclass_fields__', ()))
                and all(same(getattr(x, f), getattr(y, f)) for f in x.__dataclass_fields__))
    if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
        x, y = np.asarray(x), np.asarray(y)
        return x.shape == y.shape and bool(np.array_equal(x, y, equal_nan=x.dtype.kind == 'f'))
    if isinstance(x, (list, tuple)):
        return isinstance(y, (list, tuple)) and len(x) == len(y) and all(map(same, x, y))
    if isinstance(x, float) and isinstance(y, float) and x != x and y != y:
        return True
    return x == y


def compare(a, b) -> list[tuple[str, int, int, int]]:
    """(topic, count in a, count in b, messages that differ) per topic of either bag."""
    ma, mb = messages(a), messages(b)
    rows = []
    for topic in sorted(set(ma) | set(mb)):
        xa, xb = ma.get(topic, []), mb.get(topic, [])
        differ = sum(1 for p, q in zip(xa, xb) if p[0] != q[0] or not same(p[1], q[1])) + abs(len(xa) - len(xb))
        rows.append((topic, len(xa), len(xb), differ))
    return rows


def cdr_bytes(path, topic: str) -> list[tuple[int, bytes, bytes]]:
    """(log time, stored CDR bytes, the same message serialized again by rosbags) of a topic, by log time."""
    from rosbags.rosbag2 import Reader
    from aux_common.bagio import typestore
    from aux_common.topics import relative
    store = typestore()
    out = []
    with Reader(pathlib.Path(path)) as reader:
        conns = [c for c in reader.connections if relative(c.topic) == relative(topic)]
        if not conns:          # (no connections given: the reader yields every topic's messages)
            return []
        for c, t_ns, raw in reader.messages(connections=conns):
            raw = bytes(raw)
            out.append((t_ns, raw, bytes(store.serialize_cdr(store.deserialize_cdr(raw, c.msgtype), c.msgtype))))
    return sorted(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('a')
    parser.add_argument('b')
    parser.add_argument('--cdr', action='append', default=[], metavar='TOPIC',
                        help="also compare this topic's CDR bytes (repeatable)")
    args = parser.parse_args(argv)
    for path in (args.a, args.b):
        if not (pathlib.Path(path) / 'metadata.yaml').is_file():
            print(f'compare_results: {path}: not a rosbag2 bag (no metadata.yaml)', file=sys.stderr)
            return 2
    rows = compare(args.a, args.b)
    for topic, na, nb, differ in rows:
        print(f'{topic:<28} {na:>6} {nb:>6}  {"identical" if differ == 0 else f"{differ} differ"}')
    cdr_same = True
    for topic in args.cdr:
        xa, xb = cdr_bytes(args.a, topic), cdr_bytes(args.b, topic)
        if not xa:
            print(f'compare_results: {args.a}: no messages on {topic}', file=sys.stderr)
            return 2
        stored = sum(p[0] != q[0] or p[1] != q[1] for p, q in zip(xa, xb)) + abs(len(xa) - len(xb))
        rewritten = sum(p[0] != q[0] or p[2] != q[2] for p, q in zip(xa, xb)) + abs(len(xa) - len(xb))
        print(f'{topic:<28} {len(xa):>6} {len(xb):>6}  CDR bytes: {stored} differ as stored, '
              f'{rewritten} with the padding zero')
        cdr_same = cdr_same and rewritten == 0
    from aux_bringup.results import summary_from_results
    for path in (args.a, args.b):
        s = summary_from_results(path)
        print(f'{path}: energy from engine {s["energy_from_engine_kwh"]!r} kWh')
    return 0 if cdr_same and all(r[3] == 0 for r in rows) else 1


if __name__ == '__main__':
    sys.exit(main())
