"""Controller settings (aux_controller.settings): range and choice checks, the YAML file and its errors."""
import pytest

from aux_controller.settings import ControllerSettings, SettingsError


@pytest.mark.parametrize('changes, word', [
    ({'horizon_s': 50.0}, 'control_horizon_s'),
    ({'solver': 'magic'}, 'solver'),
    ({'soc_min': 0.95}, 'soc_min'),
    ({'pump_min': 0.0}, 'pump_min'),
    ({'guard_release_per_s': 0.0}, 'guard_release_per_s'),
    ({'guard_slew_zone_k': 20.0}, 'guard_slew_zone_k'),
    ({'guard_slew_per_s': float('nan')}, 'guard_slew_per_s'),
    ({'horizon_s': 600.5}, 'horizon_s'),
    ({'state_constraints': 'hard'}, 'state_constraints'),
    ({'barrier_init': 0.0}, 'barrier_init'),
    ({'terminal_soc_value': 'linear'}, 'terminal_soc_value'),
    ({'terminal_surplus_credit': 1.5}, 'terminal_surplus_credit'),
])
def test_settings_rejects_bad_values(changes, word):
    with pytest.raises(SettingsError, match=word):
        ControllerSettings().replace(**changes)
    with pytest.raises(SettingsError, match=word):
        ControllerSettings.from_mapping(changes)


def test_settings_yaml_round_trip(tmp_path):
    path = tmp_path / 'c.yaml'
    path.write_text('controller:\n  ros__parameters:\n    horizon_s: 300.0\n    solver: pmp\n')
    s = ControllerSettings.from_yaml(path)
    assert (s.problem.horizon_s, s.solver.method, s.problem.n_steps) == (300.0, 'pmp', 300)
    path.write_text('controller:\n  ros__parameters:\n    horizonz: 1\n')
    with pytest.raises(SettingsError, match='horizonz'):
        ControllerSettings.from_yaml(path)


@pytest.mark.parametrize('content, words', [
    (None, 'cannot read controller settings'),
    (b'controller: {ros__parameters: [1, 2\n', 'not valid YAML: line'),
    (b'\x00\x01', 'binary file'),
])
def test_settings_yaml_errors_name_the_file(tmp_path, content, words):
    path = tmp_path / 'bad.yaml'
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(SettingsError) as info:
        ControllerSettings.from_yaml(path)
    assert str(info.value).startswith(str(path)) and words in str(info.value), str(info.value)


def test_package_config_loads():
    from aux_controller.settings import default_config_path
    assert ControllerSettings.from_yaml(default_config_path()).problem.horizon_s == 600.0
