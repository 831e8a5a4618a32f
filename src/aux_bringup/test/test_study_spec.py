"""
Study specifications: the checks that stop a bad spec in one line before any task, the expansion, the keys.

The climate cases are checked against means and calendar weights computed by hand from the file.
"""
import calendar
import pathlib
import socket

import numpy as np
import pytest

from aux_bringup import study
from aux_bringup.study_spec import (climate_file_default, expand_tasks, load_spec, parse_spec, read_climate,
                                    StudySpecError)

SPEC = pathlib.Path('spec.yaml')


def parse(data):
    return parse_spec(data, SPEC)


BASE = {'routes': ['vecto_regional_delivery'], 'controllers': ['rule_based']}


def with_(**changes):
    data = dict(BASE)
    data.update(changes)
    return data


BAD = [
    ('unknown route', with_(routes=['no_such_route']), r'spec.yaml: routes\[0\]: .*no_such_route: not a bundled route'),
    ('empty routes', with_(routes=[]), r'spec.yaml: routes: is empty: the study grid has no point'),
    ('no routes', {'controllers': ['optimal']}, r'spec.yaml: routes: missing'),
    ('empty controllers', with_(controllers=[]), r'controllers: is empty'),
    ('empty ambient', with_(ambient={'values_degc': []}), r'ambient.values_degc: is empty'),
    ('empty payload', with_(payload=[]), r'payload: is empty'),
    ('hot ambient', with_(ambient={'values_degc': [20, 80]}),
     r'ambient.values_degc\[1\]: 80 degC is out of range \(-40..50 degC\)'),
    ('nan ambient', with_(ambient={'values_degc': [float('nan')]}), r'ambient.values_degc\[0\]: nan degC is out of'),
    ('text ambient', with_(ambient={'values_degc': ['warm']}),
     r"ambient.values_degc\[0\]: must be a number, got 'warm'"),
    ('negative payload', with_(payload=[-5]), r'payload\[0\].loading: -5 kg is out of range'),
    ('unknown loading', with_(payload=['heavy']), r"payload\[0\].loading: 'heavy' is not one of low, reference, full"),
    ('huge horizon', with_(horizons=[99999]), r'horizons\[0\].horizon_s: 99999 s is out of range'),
    ('tc above tp', with_(horizons=[{'horizon_s': 60, 'control_horizon_s': 100}]),
     r'horizons\[0\].control_horizon_s: 100 s is out of range \(1..60 s\)'),
    ('unknown key', with_(routs=['x']), r'spec.yaml: routs: unknown key'),
    ('unknown controller', with_(controllers=['clever']), r"controllers\[0\]: 'clever' is not one of"),
    ('bad predictor', with_(predictor=['crystal_ball']), r"predictor\[0\]: 'crystal_ball' is not one of oracle, map"),
    ('bad setting', with_(settings={'no_such_setting': 1}), r'settings: .*no_such_setting'),
    ('setting out of range', with_(settings={'time_budget_s': -1.0}), r'settings: .*time_budget_s'),
    ('horizon in settings', with_(settings={'horizon_s': 60}), r'settings.horizon_s: set the horizons under'),
    ('climate month 13', with_(ambient={'climate': {'months': [13]}}), r'ambient.climate.months\[0\]: 13 is out'),
    ('both ambients', with_(ambient={'values_degc': [1], 'climate': {}}), r'give exactly one of'),
    ('missing electrical file', with_(electrical=[{'name': 'x', 'plant_electric': 'nope.yaml'}]),
     r"electrical\[0\].plant_electric: 'nope.yaml': no such file"),
    ('not a mapping', ['routes'], r'a study is a YAML mapping'),
    ('bad vehicle', with_(vehicle='truck9'), r"vehicle: 'truck9' is neither a bundled vehicle"),
    ('zero share', with_(routes=[{'route': 'vecto_regional_delivery', 'share': 0}]), r'routes\[0\].share: must be > 0'),
]


@pytest.mark.parametrize('case,data,message', BAD, ids=[b[0] for b in BAD])
def test_bad_spec_one_line(case, data, message):
    with pytest.raises(StudySpecError, match=message) as err:
        parse(data)
    assert '\n' not in str(err.value)


def test_malformed_yaml_and_missing_file(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('routes: [vecto_regional_delivery\ncontrollers: [optimal]\n')
    with pytest.raises(StudySpecError, match=r'bad.yaml: not valid YAML: line \d+, column \d+') as err:
        load_spec(path)
    assert '\n' not in str(err.value)
    with pytest.raises(StudySpecError, match=r'missing.yaml: cannot read study specification'):
        load_spec(tmp_path / 'missing.yaml')


def test_urban_delivery_reference_payload_is_refused_at_expansion():
    spec = parse(with_(routes=[{'route': 'vecto_urban_delivery'}], payload=['reference']))
    with pytest.raises(StudySpecError, match=r'payload .reference. on route vecto_urban_delivery .urban_delivery.: '
                                             r'.*no urban_delivery payloads'):
        expand_tasks(spec)


def test_expansion_counts_weights_and_masses():
    spec = parse(with_(routes=[{'route': 'vecto_regional_delivery', 'share': 3}, {'route': 'vecto339_long_haul'}],
                       ambient={'values_degc': [0, 20], 'weights': [1, 3]},
                       payload=[{'loading': 'low', 'share': 1}, {'loading': 'full', 'share': 1}],
                       controllers=['optimal', 'rule_based'], predictor=['oracle', 'map'],
                       horizons=[300, {'horizon_s': 600, 'control_horizon_s': 100}]))
    tasks = expand_tasks(spec)
    missions = 2 * 2 * 2
    # traditional (the baseline, added) and rule_based once per mission; optimal x 2 predictors x 2 horizons
    assert len(tasks) == missions * (1 + 1 + 4)
    base = [t for t in tasks if t['controller'] == 'traditional']
    assert sum(t['weight'] for t in base) == pytest.approx(1.0)
    w = {(t['route'], t['ambient_degc'], t['loading']): t['weight'] for t in base}
    assert w[('vecto_regional_delivery', 20.0, 'full')] == pytest.approx(0.75 * 0.75 * 0.5)
    assert w[('vecto339_long_haul', 0.0, 'low')] == pytest.approx(0.25 * 0.25 * 0.5)
    masses = {(t['route'], t['loading']): t['gross_mass_kg'] for t in base}
    assert masses[('vecto_regional_delivery', 'low')] == 7100.0 + 7500.0 + 2600.0   # generic tractor + ST1 + low
    assert masses[('vecto339_long_haul', 'full')] == 40000.0
    assert {t['horizon_s'] for t in tasks if t['controller'] == 'optimal'} == {300.0, 600.0}
    assert all(t['predictor'] is None and t['horizon_s'] is None for t in tasks if t['controller'] != 'optimal')


def test_keys_follow_the_physics_not_the_labels():
    a = expand_tasks(parse(with_(routes=[{'route': 'vecto_regional_delivery', 'share': 1}])))
    b = expand_tasks(parse(with_(routes=[{'route': 'vecto_regional_delivery', 'share': 5, 'name': 'RD'}])))
    keys_a = [study.task_key(t, 'code1') for t in a]
    assert keys_a == [study.task_key(t, 'code1') for t in b]            # a label or a share runs nothing again
    assert len(set(keys_a)) == len(keys_a)
    assert keys_a != [study.task_key(t, 'code2') for t in a]            # a new code version runs everything again
    c = expand_tasks(parse(with_(ambient={'values_degc': [21.0]})))
    assert study.task_key(c[0], 'code1') not in keys_a
    # the road depends on route, ambient, mass, vehicle and driver, not on the controller
    assert len({study.road_key(t, 'code1') for t in a}) == 1


@pytest.fixture
def climate_csv(tmp_path):
    """A year of hourly temperatures with a season, a day and some noise (the real file is not shipped)."""
    t = np.arange(8760) * 3600.0
    day = t / 86400.0
    rng = np.random.default_rng(7)
    temp = 10.0 - 10.0 * np.cos(2 * np.pi * day / 365.0) - 4.0 * np.cos(2 * np.pi * day) + rng.normal(0, 1.5, 8760)
    path = tmp_path / 'climate.csv'
    np.savetxt(path, np.column_stack([t, temp]), delimiter=',', header='t,T', comments='', fmt='%.3f')
    return path


def test_climate_grid_means_and_calendar_weights(climate_csv):
    temps = read_climate(climate_csv)
    assert temps.shape == (8760,)
    grid = {'file': str(climate_csv), 'months': [1, 2, 7], 'departure_hours': [6, 14]}
    spec = parse(with_(ambient={'climate': grid}))
    cases = {a.label: a for a in spec.ambient}
    jan = temps[:31 * 24].reshape(31, 24)
    assert cases['Jan 06h'].degc == pytest.approx(np.mean(jan[:, 6]), abs=1e-3)
    start_jul = sum(calendar.monthrange(2017, m)[1] for m in range(1, 7)) * 24
    jul = temps[start_jul:start_jul + 31 * 24].reshape(31, 24)
    assert cases['Jul 14h'].degc == pytest.approx(np.mean(jul[:, 14]), abs=1e-3)
    assert cases['Feb 06h'].weight == pytest.approx(28 / (2 * (31 + 28 + 31)))
    assert cases['Jul 14h'].degc > cases['Jan 06h'].degc + 10.0


def test_the_climate_file_is_found_where_the_machine_has_it_or_named_in_the_error(tmp_path, monkeypatch):
    monkeypatch.delenv('AUX_CLIMATE_FILE', raising=False)
    monkeypatch.setenv('AUX_STACK_ROOT', str(tmp_path / 'ws'))
    assert climate_file_default() is None
    with pytest.raises(StudySpecError, match=r'ambient.climate.file: no climate file given.*TUMFTM/TruckBatteryDesign'):
        parse(with_(ambient={'climate': {'months': [1]}}))
    monkeypatch.setenv('AUX_CLIMATE_FILE', str(tmp_path / 'c.csv'))
    assert climate_file_default() == tmp_path / 'c.csv'


def test_climate_samples_are_hours_of_the_file_and_reproducible(climate_csv):
    temps = read_climate(climate_csv)
    c = {'file': str(climate_csv), 'samples': 20, 'seed': 3, 'departure_hours': [7, 16]}
    spec = parse(with_(ambient={'climate': dict(c)}))
    again = parse(with_(ambient={'climate': dict(c)}))
    assert spec.ambient == again.ambient
    assert len(spec.ambient) == 20 and sum(a.weight for a in spec.ambient) == pytest.approx(1.0)
    for a in spec.ambient:
        month, day = int(a.label[5:7]), int(a.label[8:10])
        hour_of_year = (sum(calendar.monthrange(2017, m)[1] for m in range(1, month)) + day - 1) * 24 + a.departure_hour
        assert a.degc == pytest.approx(temps[hour_of_year], abs=1e-3)
        assert a.departure_hour in (7, 16)


def test_example_spec_expands():
    spec = load_spec(pathlib.Path(study.__file__).resolve().parents[1] / 'config' / 'study_example.yaml')
    tasks = expand_tasks(spec)
    assert len(tasks) == 24 and spec.settings == {'time_budget_s': 30.0}


# ------------------------------------------------------------------------------------------------
# The command: one line on stderr, status 2, before any task starts

def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


@pytest.mark.parametrize('text,message', [
    ('routes: [nowhere]\ncontrollers: [rule_based]\n', 'nowhere: not a bundled route'),
    ('routes: []\n', 'routes: is empty'),
    ('routes: [vecto_regional_delivery]\nambient: {values_degc: [99]}\n', '99 degC is out of range'),
    ('routes: [vecto_regional_delivery\n', 'not valid YAML'),
])
def test_cli_bad_spec_one_line_no_task(tmp_path, capsys, text, message):
    path = tmp_path / 'study.yaml'
    path.write_text(text)
    rc = study.main(['--spec', str(path), '--output', str(tmp_path / 'out'), '--no-progress'])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count('\n') == 1 and err.startswith('study: ') and message in err
    assert not (tmp_path / 'out').exists()


def test_cli_unreachable_scheduler_one_line(tmp_path, capsys):
    path = tmp_path / 'study.yaml'
    path.write_text('routes: [vecto_regional_delivery]\ncontrollers: [rule_based]\n')
    address = f'tcp://127.0.0.1:{_free_port()}'
    rc = study.main(['--spec', str(path), '--output', str(tmp_path / 'out'), '--scheduler', address])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count('\n') == 1 and f'scheduler {address}: cannot connect' in err
    assert not (tmp_path / 'out').exists()
    rc = study.main(['--spec', str(path), '--output', str(tmp_path / 'out'), '--scheduler', 'nonsense:://x'])
    assert rc == 2 and capsys.readouterr().err.count('\n') == 1
