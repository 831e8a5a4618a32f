"""run_graph's node commands: what runs on sim time, and how often the nodes off the critical path report progress."""
from support.graph_harness import graph_args

from aux_bringup.graph import node_commands, PROGRESS_PERIOD_S, RESULT_TOPICS
from aux_common.node_util import GRAPH_TOPICS, STAMPED_TYPES
from aux_common.topics import relative


def commands():
    return node_commands(graph_args(controller='rule_based', time_budget_s=None), 'bags/koblenz_trier', 'out')


def test_the_recorder_runs_without_sim_time_since_every_result_topic_is_stamped():
    """Its log time is each message's header stamp; an unstamped result topic would get wall time instead."""
    by_name = {relative(t): msgtype for t, (msgtype, _) in GRAPH_TOPICS.items()}
    assert all(by_name[relative(t)] in STAMPED_TYPES for t in RESULT_TOPICS)
    cmds = commands()
    assert not any('use_sim_time' in arg for arg in cmds['recorder'])
    for node in ('plant', 'predictor', 'controller'):
        assert 'use_sim_time:=true' in cmds[node], node


def test_the_player_is_told_the_period_the_recorder_and_the_predictor_report_at():
    cmds = commands()
    rec, play = cmds['recorder'], cmds['player']
    assert float(rec[rec.index('--progress-period-s') + 1]) == PROGRESS_PERIOD_S > 0
    assert float(play[play.index('--lagging-period-s') + 1]) == PROGRESS_PERIOD_S
    lagging = play[play.index('--lagging-topics') + 1:play.index('--max-lag-steps')]
    assert 'recorder/progress' in lagging and 'predictor/progress' in lagging
    pred = cmds['predictor']
    assert f'progress_period_s:={PROGRESS_PERIOD_S}' in pred
    answers = play[play.index('--answer-topics') + 1:play.index('--lagging-topics')]
    assert not {'recorder/progress', 'predictor/progress'} & set(answers)   # never waited for at every step
