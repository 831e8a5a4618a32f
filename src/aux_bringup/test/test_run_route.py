"""
run_route, the in-process closed loop's command-line tool.

Its JSON summary, results bag and figure, and its one-line error on a missing bag.
"""
import json

import pytest

from aux_bringup.run_route import main
from aux_common.bagio import read_messages


@pytest.mark.slow
def test_run_route_cli(route_profile_bag, tmp_path, capsys):
    out = tmp_path / 'out.json'
    rc = main(['--bag', str(route_profile_bag), '--controller', 'rule_based', '--json', str(out),
               '--output', str(tmp_path / 'bag')])
    assert rc == 0
    # progress in a log (stderr not a terminal): one line per tenth of the 900 steps, the last one complete
    progress = [line for line in capsys.readouterr().err.splitlines() if line.startswith('[run_route] rule_based')]
    assert len(progress) == 11, progress
    assert progress[0].startswith('[run_route] rule_based 1/900 steps')
    assert progress[5].startswith('[run_route] rule_based 450/900 steps (50 %)') and 'min left' in progress[5]
    assert progress[-1].startswith('[run_route] rule_based 900/900 steps (100 %), t=900 s')
    d = json.loads(out.read_text())
    for key in ('duration_s', 'distance_km', 'energy_from_engine_kwh', 'fuel_l', 'coolant_temp_c', 'soc',
                'constraint_violation_s', 'fallback_s', 'solve_time_ms', 'inputs'):
        assert key in d
    assert d['duration_s'] == 900.0
    from aux_common.road_bag import read_road_bag
    route = read_road_bag(route_profile_bag).route
    assert d['inputs']['route'] == route.name and d['inputs']['bag'] == str(route_profile_bag)
    assert d['inputs']['route_length_km'] == pytest.approx((route.distance_m[-1] - route.distance_m[0]) / 1e3)
    assert d['inputs']['software_version'] not in ('', 'unknown') and 'coolant_max_degc' in d['inputs']['settings']
    topics = {t for t, _, _ in read_messages(tmp_path / 'bag')}
    assert topics == {'/vehicle/state', '/plant/state', '/controller/command', '/controller/status',
                      '/plant/external_variables'}   # fully qualified, as rosbag2 stores them
    assert (tmp_path / 'bag.png').is_file()


def test_run_route_without_progress_writes_nothing_on_stderr(route_profile_bag, tmp_path, capsys):
    rc = main(['--bag', str(route_profile_bag), '--controller', 'traditional', '--json', str(tmp_path / 'out.json'),
               '--no-progress', '--no-figure'])
    assert rc == 0 and '[run_route]' not in capsys.readouterr().err


def test_run_route_cli_bad_input(tmp_path, capsys):
    assert main(['--bag', str(tmp_path / 'missing'), '--controller', 'optimal']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'not found' in err[0]
