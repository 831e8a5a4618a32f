"""Calibration recovers known parameter values from a bag with measurement noise."""
import numpy as np
import pytest

from aux_common.results_bag import write_results_bag
from aux_plant import calibrate_cli
from aux_plant.calibrate import calibrate, read_recording
from aux_plant.plant import simulate_plant
from aux_plant.plant_params import load_plant_params
from aux_truck.synthetic import hilly_profile

TRUE = {'radiator.air_side_ua_design_w_per_k': 7000.0, 'air_path.ram_pressure_recovery': 0.3}


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    base = load_plant_params('electric')
    truth = base.replace(TRUE, source='truth for the test')
    trace = hilly_profile(7, 1500.0, 25.0)
    rng = np.random.default_rng(3)
    commands = np.repeat(rng.uniform([0.2, 0.05, 0.2], [1.0, 1.0, 0.8], (len(trace) // 100 + 1, 3)), 100,
                         axis=0)[:len(trace)]
    r = simulate_plant(trace, truth, commands=commands, coolant_temp_degc=80.0)
    path = tmp_path_factory.mktemp('bags') / 'calib_bag'
    r['coolant_temp_degc'] = r['coolant_temp_degc'] + np.random.default_rng(5).normal(0.0, 0.2, len(trace))
    write_results_bag(path, trace, r, 'electric', (80.0, 0.5), commands=commands, modes=['test'] * len(trace))
    return path


@pytest.mark.slow
def test_recording_reads_back(bag):
    rec = read_recording(bag)
    n = len(hilly_profile(7, 1500.0, 25.0))
    assert rec.variant == 'electric' and len(rec.trace) == n
    assert rec.commands.shape == (n, 3)
    # initial state, then each step
    assert rec.measured_time_s[0] == 0.0 and rec.measured_time_s[1] == pytest.approx(1.0)
    assert rec.initial_coolant_degc == 80.0


@pytest.mark.slow
def test_calibration_recovers_known_values(bag):
    rec = read_recording(bag)
    result = calibrate(rec, load_plant_params('electric'), list(TRUE))
    for name, value in TRUE.items():
        assert result.fitted_values[name] == pytest.approx(value, rel=0.05), name
    assert result.rmse_k < 0.25            # noise level 0.2 K
    assert result.rmse_before_k > 2 * result.rmse_k
    assert result.params.sources['air_path.ram_pressure_recovery'].startswith('fitted by calibrate')


@pytest.mark.slow
def test_cli_writes_a_loadable_file_and_rejects_bad_input(bag, tmp_path, capsys):
    out = tmp_path / 'fitted.yaml'
    assert calibrate_cli.main(['--bag', str(bag), '--params', 'radiator.air_side_ua_design_w_per_k',
                               '--output', str(out)]) == 0
    printed = capsys.readouterr().out
    assert 'RMSE' in printed and 'max error' in printed
    fitted = load_plant_params(out)
    assert fitted['radiator.air_side_ua_design_w_per_k'] != 9000.0
    assert calibrate_cli.main(['--bag', str(bag), '--params', 'radiator.colour']) == 1
    assert 'unknown plant parameter' in capsys.readouterr().err
    assert calibrate_cli.main(['--bag', str(tmp_path / 'nope'), '--params', 'fan.drive_ratio']) == 1
    assert 'bag not found' in capsys.readouterr().err
    assert calibrate_cli.main(['--bag', str(bag), '--params', 'generator.efficiency']) == 1
    assert 'cannot be fitted' in capsys.readouterr().err
    assert calibrate_cli.main(['--bag', str(bag), '--params', 'fan.drive_ratio',
                               '--plant-params-file', 'mechanical']) == 1
    assert 'does not match' in capsys.readouterr().err


@pytest.mark.slow
def test_mechanical_bag_without_commands_recovers_the_engine_heat_capacity(tmp_path):
    """The paper's Table 2 slack parameter: the engine heat capacitance, seen in a warm-up."""
    from aux_truck.synthetic import synthetic_trace
    kmh = 1 / 3.6
    base = load_plant_params('mechanical')
    truth = base.replace({'engine.metal_heat_capacity_j_per_k': 4.0e5}, source='truth for the test')
    trace = synthetic_trace([(300, 85 * kmh, 0.0), (900, 60 * kmh, 0.04), (600, 88 * kmh, -0.02), (600, 85 * kmh, 0.0)],
                            ambient_temp_degc=30.0)
    r = simulate_plant(trace, truth, coolant_temp_degc=60.0)
    r['coolant_temp_degc'] = r['coolant_temp_degc'] + np.random.default_rng(9).normal(0.0, 0.2, len(trace))
    write_results_bag(tmp_path / 'mech', trace, r, 'mechanical', (60.0, 0.5))
    rec = read_recording(tmp_path / 'mech')
    assert rec.commands is None and rec.variant == 'mechanical'
    result = calibrate(rec, base, ['engine.metal_heat_capacity_j_per_k'])
    assert result.fitted_values['engine.metal_heat_capacity_j_per_k'] == pytest.approx(4.0e5, rel=0.03)
    assert result.rmse_k < 0.25


def test_no_command_messages_read_as_the_reference_behaviour_and_a_mix_is_refused(tmp_path):
    """The traditional truck's node publishes commands of three NaN: no command, not a malformed one."""
    from aux_plant.calibrate import CalibrationError
    trace = hilly_profile(3, 200.0, 25.0)
    r = simulate_plant(trace, load_plant_params('mechanical'), coolant_temp_degc=80.0)
    none = np.full((len(trace), 3), np.nan)
    write_results_bag(tmp_path / 'trad', trace, r, 'mechanical', (80.0, 0.5), commands=none,
                      modes=['traditional'] * len(trace))
    rec = read_recording(tmp_path / 'trad')
    assert rec.commands is None and rec.variant == 'mechanical'
    mixed = none.copy()
    mixed[5:] = 0.5
    write_results_bag(tmp_path / 'mixed', trace, r, 'mechanical', (80.0, 0.5), commands=mixed,
                      modes=['x'] * len(trace))
    with pytest.raises(CalibrationError, match=r'mixes commands with "no command" .* first at message 0'):
        read_recording(tmp_path / 'mixed')
