"""The per-hop timing table from hand-made trace records (aux_common.hop_trace)."""
import numpy as np
import pytest

from aux_common.hop_trace import format_table, HEADER, hop_table, parse_lines, Record, TraceBuffer, TraceError

MS = 1_000_000
S = 1_000_000_000


def _steps():
    """Three 1 s steps starting at wall 0, 10 and 30 ms, each answered 8 ms after its start."""
    out = []
    for k, start in enumerate((0, 10, 30)):
        stamp = 100 * S + k * S
        out.append(Record('player', 'step', '', stamp, start * MS, (start + 8) * MS))
        out.append(Record('player', 'pub', 'vehicle/state', stamp, start * MS, start * MS + MS // 2))
        # the plant's callback starts 2, 3, 4 ms after the step start and takes 1, 1, 4 ms
        begin = start + 2 + k
        out.append(Record('plant', 'cb', 'vehicle/state', stamp, begin * MS, (begin + (4 if k == 2 else 1)) * MS))
    out.append(Record('plant', 'gate', '', 101 * S, 12 * MS, 13 * MS))
    return out


def _row(rows, hop):
    (row,) = [r for r in rows if r.hop == hop]
    return row


def test_table_by_hand():
    rows, totals = hop_table(_steps())
    assert totals['steps'] == 3
    assert totals['played_wall_s'] == pytest.approx(0.038)          # 0 to 30 + 8 ms
    assert totals['sim_s'] == pytest.approx(3.0)                      # 2 s between the stamps of 3 steps of 1 s
    assert totals['wall_ms_per_sim_s'] == pytest.approx(38.0 / 3.0)
    assert totals['published_per_sim_s'] == {'vehicle/state': pytest.approx(1.0)}
    assert totals['delivered_per_sim_s'] == {'plant <- vehicle/state': pytest.approx(1.0)}
    step = _row(rows, 'player: step, first publish to last answer')
    assert (step.n, step.median_ms, step.p90_ms, step.share) == (3, 8.0, 8.0, pytest.approx(24.0 / 38.0))
    period = _row(rows, 'player: step period')
    assert (period.n, period.median_ms, period.p90_ms, period.share) == (2, 15.0, 20.0, None)
    delay = _row(rows, 'plant: vehicle/state step start -> callback')
    assert (delay.median_ms, delay.p90_ms, delay.share) == (3.0, 4.0, None)
    cb = _row(rows, 'plant: vehicle/state callback')
    assert (cb.median_ms, cb.p90_ms, cb.share) == (1.0, 4.0, pytest.approx(6.0 / 38.0))
    gate = _row(rows, 'plant: lockstep gate wait')
    assert (gate.n, gate.median_ms, gate.share) == (1, 1.0, pytest.approx(1.0 / 38.0))
    pub = _row(rows, 'player: publish vehicle/state')
    assert pub.median_ms == 0.5
    # pipeline order: the player's rows before the plant's, a node's callbacks before its publishes
    hops = [r.hop for r in rows]
    assert hops.index('player: publish vehicle/state') < hops.index('plant: vehicle/state step start -> callback')
    assert hops.index('plant: vehicle/state callback') < hops.index('plant: lockstep gate wait')
    text = format_table(rows, totals)
    assert 'plant: vehicle/state callback' in text and '15.8%' in text
    assert '12.67 ms per simulated second' in text


def test_p90_is_the_nearest_rank():
    from aux_common.hop_trace import _p90
    # 10 values: the 9th (linear interpolation would give 9.1); 11 values: the 10th (9.9 ranks up);
    # 20 values: the 18th; one value: itself
    assert _p90([float(v) for v in range(10, 0, -1)]) == 9.0
    assert _p90([float(v) for v in range(1, 12)]) == 10.0
    assert _p90([float(v) for v in range(1, 21)]) == 18.0
    assert _p90([2.5]) == 2.5
    # the same value as the sorted list's element ceil(0.9 n) (the table's definition so far) for every n
    rng = np.random.default_rng(3)
    for n in range(1, 400):
        values = list(rng.exponential(3.0, n))
        assert _p90(values) == sorted(values)[-(-9 * n // 10) - 1]


def test_callback_of_a_stamp_no_step_has_only_its_own_time():
    records = _steps() + [Record('recorder', 'cb', '/diagnostics', 7 * S, 5 * MS, 6 * MS)]
    rows, _ = hop_table(records)
    assert [r.hop for r in rows if r.hop.startswith('recorder')] == ['recorder: /diagnostics callback']


def test_buffer_round_trip(tmp_path):
    buf = TraceBuffer('plant', tmp_path)
    buf.add('cb', 'vehicle/state', 5, 10, 20)
    buf.add('pub', 'plant/state', None, 30, 31)
    path = buf.write(42)
    assert path.name == 'plant.42.tsv'
    assert parse_lines(path.read_text().splitlines(keepends=True)) == [
        Record('plant', 'cb', 'vehicle/state', 5, 10, 20), Record('plant', 'pub', 'plant/state', -1, 30, 31)]


@pytest.mark.parametrize('lines, message', [
    (['node\tkind\n'], 'line 1: expected the header'),
    ([HEADER, 'plant\tcb\tx\t1\t2'], 'line 2: expected 6 tab-separated fields, got 5'),
    ([HEADER, 'plant\tsend\tx\t1\t2\t3'], "line 2: unknown kind 'send'"),
    ([HEADER, 'plant\tcb\tx\t1\t2.5\t3'], 'line 2: stamp_ns, t0_ns, t1_ns must be integers'),
    ([HEADER, 'plant\tcb\tx\t1\t3\t2'], 'line 2: t1_ns 2 before t0_ns 3'),
])
def test_bad_lines(lines, message):
    with pytest.raises(TraceError, match=message):
        parse_lines(lines, 'f.tsv')


def test_too_few_steps():
    with pytest.raises(TraceError, match='1 player step'):
        hop_table(_steps()[:3])
