"""The summary's count of lockstep steps that went on without their input, from the node logs."""
from aux_bringup.graph import lockstep_steps_went_on


def test_counts_the_warning_lines_of_plant_and_controller_and_the_players_late_answers(tmp_path):
    (tmp_path / 'plant.log').write_text(
        '[INFO] [1.0] [plant]: plant ready\n'
        '[WARN] [2.0] [plant]: lockstep: the step went on without the command stamped 12.0 s\n'
        '[WARN] [3.0] [plant]: mechanical fallback at t=13.0 s: command stale\n'
        '[WARN] [4.0] [plant]: lockstep: the step went on without the command stamped 13.0 s\n')
    (tmp_path / 'controller.log').write_text(
        '[WARN] [2.5] [controller]: lockstep: the step went on without the prediction for t=100 s\n')
    (tmp_path / 'player.log').write_text('[play] 10/10 steps, t=9 s\n'
                                         '[play] published 30 messages in 10 steps, 3 late answers\n')
    assert lockstep_steps_went_on(tmp_path) == {'plant': 2, 'controller': 1, 'player': 3}


def test_a_player_log_without_its_final_line_gives_none(tmp_path):
    for name in ('plant', 'controller'):
        (tmp_path / f'{name}.log').write_text('')
    (tmp_path / 'player.log').write_text('[play] 4/10 steps, t=3 s\n')
    assert lockstep_steps_went_on(tmp_path) == {'plant': 0, 'controller': 0, 'player': None}
