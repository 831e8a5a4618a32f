"""bench/predictor_step.py: the output comparison by hand-made values, and a replay against the node's sequence."""
import numpy as np

from support.bench_scripts import load


def test_compare_finds_every_kind_of_difference():
    compare = load('predictor_step').compare
    ref = {'forecast_v1_heat_to_coolant_w': np.array([1.0, 2.0, np.nan]), 'fix_accepted': np.array([True, False]),
           'status_message': np.array(['ok', 'warn']), 'fix_stamp_ns': np.array([1, 2], dtype=np.int64)}
    assert compare(dict(ref), ref) == []
    new = dict(ref, forecast_v1_heat_to_coolant_w=np.array([1.0, 2.0 + 2 ** -51, np.nan]))
    (line,) = compare(new, ref)
    assert line.startswith('forecast_v1_heat_to_coolant_w: 1 of 3 differ') and 'largest |diff| 4.44e-16' in line
    (line,) = compare(dict(ref, forecast_v1_heat_to_coolant_w=np.array([1.0, 2.0, 0.0])), ref)
    assert 'NaN/inf pattern changed: 1' in line
    (line,) = compare(dict(ref, forecast_v1_heat_to_coolant_w=np.array([1.0, 2.0, -np.nan])), ref)
    assert line == 'forecast_v1_heat_to_coolant_w: equal values, different bits (signed zeros or NaN payloads)'
    (line,) = compare(dict(ref, fix_accepted=np.array([True, True])), ref)
    assert line.startswith('fix_accepted: 1 of 2 differ; first at index 1')
    (line,) = compare(dict(ref, status_message=np.array(['ok'])), ref)
    assert 'shape (1,) here, (2,) in the reference' in line
    without = {k: v for k, v in ref.items() if k != 'fix_stamp_ns'}
    assert compare(without, ref) == ['fix_stamp_ns: only in the reference']


def test_replay_takes_every_fix_and_predicts_and_reports_on_the_node_periods(short_hill_bag, tmp_path):
    bench = load('predictor_step')
    outputs, cpu, total, sim_s = bench.replay(short_hill_bag, 'oracle', 120.0)
    arrays = outputs.arrays()
    states = [s for s, topic, _ in bench.read_bag(short_hill_bag)[1] if topic == 'vehicle/state']
    n = len(states)
    # one fix per state, each taken in by the next state: all but the last; one forecast per 10 s, a status per 5 s
    assert cpu['update_fix'][0] == n - 1 and arrays['fix_accepted'].all()
    assert np.array_equal(arrays['fix_stamp_ns'], states[:-1])
    assert np.array_equal(arrays['forecast_stamp_ns'], states[::10])
    assert np.array_equal(arrays['status_stamp_ns'], states[::5])
    assert set(arrays['forecast_n'][:-12]) == {120} and arrays['forecast_n'][-1] < 120   # cut at the route's end
    assert sim_s == (states[-1] - states[0]) / 1e9
    # the saved file compares equal to a second replay
    np.savez_compressed(tmp_path / 'ref.npz', **arrays)
    with np.load(tmp_path / 'ref.npz') as ref:
        assert bench.compare(bench.replay(short_hill_bag, 'oracle', 120.0)[0].arrays(), dict(ref)) == []
