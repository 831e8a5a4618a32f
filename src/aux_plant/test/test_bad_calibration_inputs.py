"""
Bad bags and arguments given to calibration (bad-input corpus).

The bags of support.bad_inputs.BAG_CASES go to calibration's reader read_recording and to the calibrate tool in-process,
and bad arguments to calibrate: a BagError or CalibrationError naming the bag on one line, or exit status != 0 with one
line on stderr and no file written. Two of the bags through a real calibrate process:
tests/test_bad_inputs_processes.py.
"""
import pytest
from support.bad_inputs import bag_case, BAG_CASE_IDS, bag_params, check_bag_target, write_bag
from support.cli import assert_one_line_error, in_process_cli

from aux_common.bagio import BagError
from aux_plant.calibrate import CalibrationError, read_recording
from aux_plant.calibrate_cli import main as calibrate


@pytest.mark.parametrize('case_id,builder,pattern', bag_params('read_recording'), ids=BAG_CASE_IDS)
def test_bag_read_recording(case_id, builder, pattern, tmp_path):
    check_bag_target(read_recording, (BagError, CalibrationError), builder, pattern, tmp_path)


def test_bag_good_one_is_accepted_by_read_recording(tmp_path):
    """The corpus' good bag is a recording calibration reads (so the cases above fail for their one fault)."""
    path = write_bag(tmp_path / 'bag', n=8)
    rec = read_recording(path)
    assert len(rec.trace) == 8 and rec.initial_coolant_degc == 85.0


CALIBRATE_CASES = ['missing-metadata', 'truncated-mcap', 'no-vehicle-state', 'wrong-type', 'stamps-backwards',
                   'nan-in-vehicle-state', 'command-out-of-range']


@pytest.mark.parametrize('case_id', CALIBRATE_CASES)
def test_bag_calibrate_cli(case_id, tmp_path, capsys):
    builder, expected = bag_case(case_id)
    path = builder(tmp_path)
    rc, err = in_process_cli(calibrate, ['--bag', str(path), '--params', 'radiator.air_side_ua_design_w_per_k',
                                         '--output', str(tmp_path / 'out.yaml')], capsys)
    assert_one_line_error(rc, err, str(path), expected['read_recording'])
    assert not (tmp_path / 'out.yaml').exists()


UA = 'radiator.air_side_ua_design_w_per_k'
CLI_CASES = [
    # (id, argv builder(tmp, bag, corpus) -> argv, input named, message regex)
    ('calibrate-unknown-param', lambda t, b, c: ['--bag', str(b), '--params', 'radiator.bogus'],
     '--params', r"unknown plant parameter 'radiator.bogus'"),
    ('calibrate-bool-param', lambda t, b, c: ['--bag', str(b), '--params', 'thermostat.locked_open'],
     '--params', r'thermostat.locked_open is not a single number'),
    ('calibrate-no-param', lambda t, b, c: ['--bag', str(b), '--params', ','],
     '--params', r'name at least one parameter'),
    ('calibrate-max-evaluations-0', lambda t, b, c: ['--bag', str(b), '--params', UA, '--max-evaluations', '0'],
     '--max-evaluations', r'must be a positive integer, got 0'),
    ('calibrate-base-missing', lambda t, b, c: ['--bag', str(b), '--params', UA, '--plant-params-file',
                                                str(t / 'none.yaml')],
     'none.yaml', r'cannot read plant parameters: No such file or directory'),
    ('calibrate-base-malformed', lambda t, b, c: ['--bag', str(b), '--params', UA, '--plant-params-file',
                                                  str(c / 'params' / 'plant_malformed.yaml')],
     'plant_malformed.yaml', r'not valid YAML: line 4, column 1'),
    ('calibrate-base-wrong-variant', lambda t, b, c: ['--bag', str(b), '--params', UA, '--plant-params-file',
                                                      'electric'],
     'plant_electric.yaml', r'variant electric does not match the bag \(mechanical\)'),
]


@pytest.mark.parametrize('case_id,argv,named,pattern', CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_cli_arguments(case_id, argv, named, pattern, tmp_path, capsys, bad_inputs):
    bag = write_bag(tmp_path / 'bag', n=8)
    rc, err = in_process_cli(calibrate, argv(tmp_path, bag, bad_inputs), capsys)
    assert_one_line_error(rc, err, named, pattern)
    assert not (tmp_path / 'c.yaml').exists() and not (tmp_path / 'o').exists()
