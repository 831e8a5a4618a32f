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


HEAVY_KG = 52000.0


@pytest.fixture(scope='module')
def heavy_bag(tmp_path_factory):
    """The first 240 s of sodertalje_norrkoping driven by a 52 t truck (the map assumes 40 t), as a road bag."""
    import dataclasses
    from aux_common.road_bag import write_road_bag
    from aux_truck.routes import load_route
    from aux_truck.simulation import simulate_from
    from aux_truck.vehicle import load_vehicle
    route = load_route('sodertalje_norrkoping')
    assumed = load_vehicle()
    assert assumed.mass_kg == 40000.0
    trace = simulate_from(route, 0.0, 0.0, 240.0, dataclasses.replace(assumed, mass_kg=HEAVY_KG))
    path = tmp_path_factory.mktemp('heavy') / 'sodertalje_norrkoping_heavy_240s'
    write_road_bag(route, trace, path)
    return path


def _heavy_run(bag, tmp_path, *switch):
    out = tmp_path / f'{len(switch)}.json'
    rc = main(['--bag', str(bag), '--controller', 'optimal', '--predictor', 'map', '--horizon-s', '60',
               '--control-horizon-s', '30', '--time-budget-s', '60', '--json', str(out), '--no-progress',
               '--no-figure', *switch])
    assert rc == 0
    return json.loads(out.read_text())


@pytest.mark.parametrize('switch, expected', [((), True), (('--estimate-mass',), True),
                                              (('--no-estimate-mass',), False)])
def test_run_route_estimate_mass_switch_is_handed_to_the_loop(route_profile_bag, monkeypatch, switch, expected):
    """The loop is stopped at its call: what run_route handed it (default on, as the predictor node's setting)."""
    import aux_bringup.closed_loop as closed_loop
    seen = []

    def stop(*args, **kwargs):
        seen.append(kwargs.get('estimate_mass'))
        raise ValueError('stopped at the loop')
    monkeypatch.setattr(closed_loop, 'run_closed_loop', stop)
    assert main(['--bag', str(route_profile_bag), '--controller', 'optimal', '--predictor', 'map', '--no-progress',
                 '--no-figure', *switch]) == 2
    assert seen == [expected]


@pytest.mark.parametrize('switch, expected', [((), 'graded'), (('--grid', 'uniform'), 'uniform'),
                                              (('--grid', 'graded', '--solver', 'pmp'), 'uniform')])
def test_run_route_grid_switch_is_handed_to_the_loop(route_profile_bag, monkeypatch, switch, expected):
    """The settings the loop gets: the graded grid by default, the 1 s grid on request, pmp always uniform."""
    import aux_bringup.closed_loop as closed_loop
    seen = []

    def stop(road, kind, settings, **kwargs):
        seen.append(settings.problem.grid)
        raise ValueError('stopped at the loop')
    monkeypatch.setattr(closed_loop, 'run_closed_loop', stop)
    assert main(['--bag', str(route_profile_bag), '--controller', 'optimal', '--no-progress', '--no-figure',
                 *switch]) == 2
    assert seen == [expected]


@pytest.mark.slow
def test_run_route_estimate_mass_switch_reaches_the_map_forecast(heavy_bag, tmp_path):
    """On by default: the forecasts use the 52 t estimate once trusted; --no-estimate-mass: no estimate at all."""
    on = _heavy_run(heavy_bag, tmp_path)
    off = _heavy_run(heavy_bag, tmp_path, '--no-estimate-mass')
    assert on['inputs']['estimate_mass'] is True and off['inputs']['estimate_mass'] is False
    m = on['mass_estimate']
    assert m['trusted'] and m['assumed_kg'] == 40000.0 and m['forecasts_with_estimate'] > 0
    assert m['mass_kg'] == pytest.approx(HEAVY_KG, rel=0.02)
    assert m['in_use_kg']['min'] == pytest.approx(HEAVY_KG, rel=0.02) and m['in_use_from_s'] < 200.0
    assert off['mass_estimate'] is None
    assert on['energy_from_engine_kwh'] != off['energy_from_engine_kwh']


@pytest.mark.parametrize('args', [['--predictor', 'oracle', '--controller', 'optimal', '--no-estimate-mass'],
                                  ['--predictor', 'map', '--controller', 'rule_based', '--estimate-mass']])
def test_run_route_estimate_mass_without_the_map_forecast_is_refused(route_profile_bag, args, capsys):
    assert main(['--bag', str(route_profile_bag), *args, '--no-progress', '--no-figure']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'estimate-mass: only with --controller optimal --predictor map' in err[0], err
