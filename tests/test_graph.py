"""
The whole graph as separate processes over real DDS (launch-free).

Every node through `ros2 run`, the results bag complete, the graph and the in-process closed loop in agreement, Ctrl-C
safe.
"""
import json
import signal
import subprocess
import time

import numpy as np
import pytest

from aux_bringup.results import load_results

pytestmark = [pytest.mark.slow, pytest.mark.processes]


@pytest.fixture(scope='module')
def graph_run(short_hill_bag, tmp_path_factory):
    out = tmp_path_factory.mktemp('graph')
    proc = subprocess.run(['ros2', 'run', 'aux_bringup', 'run_graph', '--bag', str(short_hill_bag), '--controller',
                           'optimal', '--predictor', 'oracle', '--output', str(out), '--json',
                           str(out / 'summary.json'), '--time-budget-s', '30', '--no-progress'],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, json.loads((out / 'summary.json').read_text())


@pytest.fixture(scope='module')
def in_process_runs(short_hill_bag, tmp_path_factory):
    """
    Two runs of the in-process closed loop (run_route) on the same bag.

    With the graph's settings, without wall times in the results: [(summary JSON, results bag directory)] (the agreement
    with the graph and the bit-identity of the runs are checked on the same two runs).
    """
    runs = []
    for k in range(2):
        tmp = tmp_path_factory.mktemp(f'in_process{k}')
        out = tmp / 'run'   # the same bag name in both: MCAP records it
        proc = subprocess.run(['ros2', 'run', 'aux_bringup', 'run_route', '--bag', str(short_hill_bag), '--controller',
                               'optimal', '--predictor', 'oracle', '--time-budget-s', '30', '--output', str(out),
                               '--json', str(tmp / 'summary.json'), '--no-wall-times'],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr[-3000:]
        runs.append((json.loads((tmp / 'summary.json').read_text()), out))
    return runs


def bag_counts(path):
    import yaml
    meta = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return {t['topic_metadata']['name'].lstrip('/'): t['message_count'] for t in meta['topics_with_message_count']}


def test_results_bag_has_every_topic_with_the_expected_count(graph_run, short_hill_bag):
    out, summary = graph_run
    road = bag_counts(short_hill_bag)
    n = road['vehicle/state']
    counts = bag_counts(out / 'optimal_oracle')
    assert counts['vehicle/state'] == n                 # the recorder took all the player published
    assert counts['plant/state'] == n                   # one plant answer per vehicle state
    assert counts['plant/external_variables'] == n
    assert counts['controller/command'] == n            # one command per plant state
    assert abs(counts['predictor/prediction'] - n / 10) <= 2   # every 10 s of sim time
    assert counts['controller/status'] >= summary['duration_s'] / 100 - 1  # at least one per control horizon
    assert counts['diagnostics'] > 0
    # the wall time split into starting the processes, playing and stopping adds up to it
    phases = summary['wall_phases_s']
    assert all(v > 0 for v in phases.values()), phases
    assert sum(phases.values()) == pytest.approx(summary['wall_s'], rel=1e-9)
    # the stop phase split: the nodes signalled together, each exits within their part, the recorder after
    parts = summary['stop_phases_s']
    assert parts['drain'] + parts['nodes'] + parts['recorder'] == pytest.approx(phases['stop'], rel=1e-9)
    for name in ('plant', 'predictor', 'controller'):
        assert 0 < parts[f'{name}_exit'] <= parts['nodes'], (name, parts)
    assert 0 < parts['recorder_exit'] <= parts['recorder'], parts
    log = (out / 'logs' / 'player.log').read_text()
    assert f'in {n} steps, 0 late answers' in log
    # and no plant step went on without its command, no controller step without its prediction
    assert summary['lockstep_steps_went_on'] == {'plant': 0, 'controller': 0, 'player': 0}
    # every node found the readers run_graph names for its topics (wait_for_subscribers): none waited in vain
    for name in ('plant', 'predictor', 'controller'):
        assert 'too few subscribers' not in (out / 'logs' / f'{name}.log').read_text(), name


def test_graph_agrees_with_the_in_process_closed_loop(graph_run, in_process_runs):
    out, graph = graph_run
    inproc, rr_bag = in_process_runs[0]
    e_graph, e_inproc = graph['energy_from_engine_kwh'], inproc['energy_from_engine_kwh']
    assert e_inproc > 0
    assert abs(e_graph - e_inproc) <= 0.01 * e_inproc, (e_graph, e_inproc)
    # coolant temperature trajectories on the same stamps
    g = load_results(out / 'optimal_oracle')['plant']
    r = load_results(rr_bag)['plant']
    tg, tr = g['t_s'] - g['t_s'][0], r['t_s'] - r['t_s'][0]
    n = min(len(tg), len(tr))
    assert np.allclose(tg[:n], tr[:n])
    rms = float(np.sqrt(np.mean((g['coolant_temp_degc'][:n] - r['coolant_temp_degc'][:n]) ** 2)))
    assert rms <= 0.5, f'coolant RMS difference {rms:.3f} K'


@pytest.fixture(scope='module')
def long_hill_bag(tmp_path_factory):
    """
    The short hill followed by 85 km of flat road (about 75 minutes of driving).

    Long enough that a graph run is still playing when the test interrupts it, however fast the machine: the
    short hill's 15 minutes sometimes played out before the recorder's metadata showed 50 plant states, so the
    interrupt came after a clean exit.
    """
    from support.road_bags import write_short_hill_bag
    return write_short_hill_bag(tmp_path_factory.mktemp('road') / 'long_hill', length_m=100000.0)


def test_ctrl_c_during_a_graph_run_leaves_a_readable_bag(long_hill_bag, tmp_path):
    proc = subprocess.Popen(['ros2', 'run', 'aux_bringup', 'run_graph', '--bag', str(long_hill_bag), '--controller',
                             'rule_based', '--output', str(tmp_path)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    bag = tmp_path / 'rule_based_oracle'
    deadline = time.monotonic() + 120
    # wait until the run is under way (the recorder has flushed plant states)
    while time.monotonic() < deadline:
        try:
            if bag_counts(bag).get('plant/state', 0) > 50:
                break
        except (OSError, TypeError, KeyError):
            pass
        time.sleep(0.2)
    assert proc.poll() is None, f'the run ended (exit {proc.returncode}) before it could be interrupted'
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode != 0 and 'interrupted' in err
    res = load_results(bag)
    assert len(res['plant']['t_s']) > 50
    assert np.all(np.diff(res['plant']['t_s']) > 0)


def test_in_process_runs_are_bit_identical(in_process_runs):
    import hashlib
    digests = [hashlib.sha256(b''.join(p.read_bytes() for p in sorted(out.glob('*.mcap')))).hexdigest()
               for _, out in in_process_runs]
    assert digests[0] == digests[1]


def test_graph_runs_in_lockstep_repeat_their_summary(graph_run, short_hill_bag, tmp_path):
    _, first = graph_run
    proc = subprocess.run(['ros2', 'run', 'aux_bringup', 'run_graph', '--bag', str(short_hill_bag), '--controller',
                           'optimal', '--predictor', 'oracle', '--output', str(tmp_path), '--json',
                           str(tmp_path / 's.json'), '--time-budget-s', '30', '--no-progress'],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    second = json.loads((tmp_path / 's.json').read_text())
    # a step that went on without its command, prediction or answers (a process starved past the
    # lockstep wait) can make the runs differ for a reason of the machine's: the message says so
    went_on = (first['lockstep_steps_went_on'], second['lockstep_steps_went_on'])
    for key in ('energy_from_engine_kwh', 'fuel_l', 'coolant_temp_c', 'soc', 'constraint_violation_s', 'fallback_s',
                'duration_s', 'distance_km'):
        assert first[key] == second[key], (key, first[key], second[key], 'steps that went on', went_on,
                                           'solve times', first['solve_time_ms'], second['solve_time_ms'])
