"""
Bad inputs to the bring-up's tools (bad-input corpus).

Bad bags given to the player's reader load_steps (a PlayError naming the bag on one line; values are the nodes' check,
so bags with bad values play), and bad arguments given to fit_control_model in-process (exit status != 0, one line on
stderr, nothing written). The player as a real process: tests/test_bad_inputs_processes.py.
"""
import pytest
from support.bad_inputs import BAG_CASE_IDS, bag_params, check_bag_target, write_bag
from support.cli import assert_one_line_error, in_process_cli

from aux_bringup.fit_control_model_cli import main as fit
from aux_bringup.play_node import load_steps, PlayError


@pytest.mark.parametrize('case_id,builder,pattern', bag_params('load_steps'), ids=BAG_CASE_IDS)
def test_bag_load_steps(case_id, builder, pattern, tmp_path):
    check_bag_target(load_steps, PlayError, builder, pattern, tmp_path)


def test_bag_good_one_is_accepted_by_load_steps(tmp_path):
    """The corpus' good bag plays (so the cases above fail for their one fault)."""
    path = write_bag(tmp_path / 'bag', n=8)
    steps, types = load_steps(path)
    assert len(steps) == 8 and types['vehicle/state'][0] == 'aux_msgs/msg/VehicleState'


CLI_CASES = [
    # (id, argv builder(tmp, bag, corpus) -> argv, input named, message regex)
    ('fit-params-malformed', lambda t, b, c: ['--output', str(t / 'c.yaml'), '--plant-params-file',
                                              str(c / 'params' / 'plant_malformed.yaml')],
     'plant_malformed.yaml', r'not valid YAML: line 4, column 1'),
    ('fit-params-mechanical', lambda t, b, c: ['--output', str(t / 'c.yaml'), '--plant-params-file', 'mechanical'],
     'mechanical', r'fitted to the electric variant, got mechanical'),
    ('fit-params-missing', lambda t, b, c: ['--output', str(t / 'c.yaml'), '--plant-params-file', str(t / 'none.yaml')],
     'none.yaml', r'cannot read plant parameters: No such file or directory'),
]


@pytest.mark.parametrize('case_id,argv,named,pattern', CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_cli_arguments(case_id, argv, named, pattern, tmp_path, capsys, bad_inputs):
    bag = write_bag(tmp_path / 'bag', n=8)
    rc, err = in_process_cli(fit, argv(tmp_path, bag, bad_inputs), capsys)
    assert_one_line_error(rc, err, named, pattern)
    assert not (tmp_path / 'c.yaml').exists() and not (tmp_path / 'o').exists()
