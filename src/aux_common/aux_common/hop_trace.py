"""
Per-hop timing of a lockstep graph run: the records the nodes write and the table made from them.

With AUX_HOP_TRACE=DIR every node (aux_common.node_util.install_hop_trace) keeps one record per
publish, subscription callback and lockstep-gate wait, and the player one per step, and writes them
to DIR/<node>.<pid>.tsv when it stops. Times are time.monotonic_ns() (CLOCK_MONOTONIC on Linux, one
clock for all processes of the machine), so a callback's start in one process can be subtracted
from the player's publish in another. Pure: no rclpy.

Record kinds:
- ``step`` (player): t0 before the step's first publish, t1 when all answers of the step are in;
- ``pub``: one publish call (t0, t1 around it), ``stamp_ns`` the message's header stamp;
- ``cb``: one subscription callback (t0 its start, t1 its end);
- ``gate``: a lockstep gate's wait, from hold (t0) to release (t1), ``topic`` empty.
"""
from __future__ import annotations

import dataclasses
import pathlib
import statistics
import time

import numpy as np

KINDS = ('step', 'pub', 'cb', 'gate')
HEADER = 'node\tkind\ttopic\tstamp_ns\tt0_ns\tt1_ns'
# Pipeline order of the nodes in the table.
NODE_ORDER = ('player', 'plant', 'controller', 'predictor', 'recorder')


@dataclasses.dataclass(frozen=True)
class Record:
    node: str
    kind: str
    topic: str
    stamp_ns: int
    t0_ns: int
    t1_ns: int


class TraceError(ValueError):
    """A trace file that cannot be read; the message names the file, the line and the problem."""


class TraceBuffer:
    """The records of one node, kept in memory while it runs and written once at the end."""

    def __init__(self, node: str, directory):
        self.node, self.directory = node, pathlib.Path(directory)
        self.rows: list[tuple] = []
        self.clock = time.monotonic_ns

    def add(self, kind: str, topic: str, stamp_ns: int | None, t0_ns: int, t1_ns: int) -> None:
        self.rows.append((kind, topic, -1 if stamp_ns is None else stamp_ns, t0_ns, t1_ns))

    def write(self, pid: int) -> pathlib.Path:
        self.directory.mkdir(parents=True, exist_ok=True)
        path = self.directory / f'{self.node}.{pid}.tsv'
        with open(path, 'w') as f:
            f.write(HEADER + '\n')
            for kind, topic, stamp, t0, t1 in self.rows:
                f.write(f'{self.node}\t{kind}\t{topic}\t{stamp}\t{t0}\t{t1}\n')
        return path


def parse_lines(lines, source: str = '<trace>') -> list[Record]:
    """Records from the lines of one trace file (header first); a bad line is a TraceError."""
    out = []
    for i, line in enumerate(lines, start=1):
        line = line.rstrip('\n')
        if i == 1:
            if line != HEADER:
                raise TraceError(f'{source}: line 1: expected the header {HEADER!r}, got {line!r}')
            continue
        if not line:
            continue
        fields = line.split('\t')
        if len(fields) != 6:
            raise TraceError(f'{source}: line {i}: expected 6 tab-separated fields, got {len(fields)}')
        node, kind, topic = fields[:3]
        if kind not in KINDS:
            raise TraceError(f'{source}: line {i}: unknown kind {kind!r} (one of {", ".join(KINDS)})')
        try:
            stamp, t0, t1 = (int(x) for x in fields[3:])
        except ValueError:
            raise TraceError(f'{source}: line {i}: stamp_ns, t0_ns, t1_ns must be integers') from None
        if t1 < t0:
            raise TraceError(f'{source}: line {i}: t1_ns {t1} before t0_ns {t0}')
        out.append(Record(node, kind, topic, stamp, t0, t1))
    return out


def read_trace(directory) -> list[Record]:
    """All records of the *.tsv files in ``directory``."""
    directory = pathlib.Path(directory)
    files = sorted(directory.glob('*.tsv'))
    if not files:
        raise TraceError(f'{directory}: no trace files (*.tsv)')
    records = []
    for path in files:
        with open(path) as f:
            records += parse_lines(f, str(path))
    return records


@dataclasses.dataclass(frozen=True)
class Row:
    hop: str
    n: int
    median_ms: float
    p90_ms: float
    share: float | None   # the hop's summed time over the played wall time; None for a delay


def _p90(values):
    # nearest rank: the smallest value with at least 90 % of the values at or below it
    return float(np.percentile(values, 90, method='inverted_cdf'))


def _row(hop, values_ns, wall_ns):
    ms = [v / 1e6 for v in values_ns]
    return Row(hop, len(ms), statistics.median(ms), _p90(ms), None if wall_ns is None else sum(values_ns) / wall_ns)


def _node_key(node):
    return (NODE_ORDER.index(node) if node in NODE_ORDER else len(NODE_ORDER), node)


def hop_table(records: list[Record]) -> tuple[list[Row], dict]:
    """
    The table per hop and the run's totals.

    Rows: the step (player: first publish to last answer) and the step period (start to next start);
    per node and topic the publish calls, the delay from the player's start of the step a callback's
    message is stamped with to the callback's start, and the callback's own time; per node the gate
    waits. ``share`` is each hop's summed time over the played wall time (first step start to last
    step end); a delay has none (it overlaps the hops before it). p90: the value 90 % of the hop's
    records do not exceed (nearest rank).
    Totals: steps, played wall [s], sim time [s], wall per sim second [ms/s], messages per sim second
    per topic (published) and deliveries per sim second per node and topic (callbacks).
    """
    steps = sorted((r for r in records if r.kind == 'step'), key=lambda r: r.t0_ns)
    if len(steps) < 2:
        raise TraceError(f'the trace holds {len(steps)} player step(s); at least 2 are needed')
    start = {r.stamp_ns: r.t0_ns for r in steps}
    wall_ns = steps[-1].t1_ns - steps[0].t0_ns
    sim_s = (steps[-1].stamp_ns - steps[0].stamp_ns) / 1e9 * len(steps) / (len(steps) - 1)
    rows = [_row('player: step, first publish to last answer', [r.t1_ns - r.t0_ns for r in steps], wall_ns),
            _row('player: step period', [b.t0_ns - a.t0_ns for a, b in zip(steps, steps[1:])], None)]
    groups: dict[tuple, list[Record]] = {}
    for r in records:
        if r.kind != 'step':
            groups.setdefault((r.node, r.kind, r.topic), []).append(r)
    for (node, kind, topic) in sorted(groups, key=lambda k: (_node_key(k[0]), k[1] != 'cb', k[2], k[1])):
        rs = groups[(node, kind, topic)]
        if kind == 'pub':
            rows.append(_row(f'{node}: publish {topic}', [r.t1_ns - r.t0_ns for r in rs], wall_ns))
        elif kind == 'gate':
            rows.append(_row(f'{node}: lockstep gate wait', [r.t1_ns - r.t0_ns for r in rs], wall_ns))
        else:
            delays = [r.t0_ns - start[r.stamp_ns] for r in rs if r.stamp_ns in start]
            if delays:
                rows.append(_row(f'{node}: {topic} step start -> callback', delays, None))
            rows.append(_row(f'{node}: {topic} callback', [r.t1_ns - r.t0_ns for r in rs], wall_ns))
    published: dict[str, int] = {}
    delivered: dict[str, int] = {}
    for r in records:
        if r.kind == 'pub':
            published[r.topic] = published.get(r.topic, 0) + 1
        elif r.kind == 'cb':
            key = f'{r.node} <- {r.topic}'
            delivered[key] = delivered.get(key, 0) + 1
    totals = {'steps': len(steps), 'played_wall_s': wall_ns / 1e9, 'sim_s': sim_s,
              'wall_ms_per_sim_s': wall_ns / 1e6 / sim_s,
              'published_per_sim_s': {t: n / sim_s for t, n in sorted(published.items())},
              'delivered_per_sim_s': {t: n / sim_s for t, n in sorted(delivered.items())}}
    return rows, totals


def format_table(rows: list[Row], totals: dict) -> str:
    """The table as text: one line per hop, then the totals and the message rates."""
    width = max(len(r.hop) for r in rows)
    lines = [f'{"hop":<{width}}  {"n":>6}  {"median ms":>9}  {"p90 ms":>8}  {"share":>6}']
    for r in rows:
        share = '-' if r.share is None else f'{100 * r.share:.1f}%'
        lines.append(f'{r.hop:<{width}}  {r.n:>6}  {r.median_ms:>9.3f}  {r.p90_ms:>8.3f}  {share:>6}')
    lines.append(f'{totals["steps"]} steps, {totals["sim_s"]:.0f} s simulated in {totals["played_wall_s"]:.2f} s '
                 f'played: {totals["wall_ms_per_sim_s"]:.2f} ms per simulated second')
    pub = totals['published_per_sim_s']
    lines.append(f'published per simulated second: {sum(pub.values()):.2f} messages: '
                 + ', '.join(f'{t} {n:.2f}' for t, n in pub.items()))
    dl = totals['delivered_per_sim_s']
    lines.append(f'callbacks per simulated second: {sum(dl.values()):.2f}: '
                 + ', '.join(f'{t} {n:.2f}' for t, n in dl.items()))
    return '\n'.join(lines)
