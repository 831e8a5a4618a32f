"""
Faults in the running graph (real processes over DDS): a killed controller, a silent predictor, dropped messages.

The plant must keep the engine cool and the results must say what happened.
"""
import json

import numpy as np
import pytest
from support.graph_harness import Graph, graph_args, wait_until

from aux_bringup.graph import PROGRESS_PERIOD_S
from aux_bringup.results import load_results

pytestmark = [pytest.mark.slow, pytest.mark.processes]


def test_killed_controller_gives_mechanical_fallback_within_2_s_and_a_restart_takes_over(short_hill_bag, tmp_path):
    import time
    g = Graph(short_hill_bag, tmp_path, graph_args(controller='rule_based'),
              player_args=['--rate', '20', '--wait-topics', 'vehicle/state', '--wait-subscribers', '2'])
    try:
        g.start('recorder', 'plant', 'predictor', 'controller')
        # The nodes up before the route starts (a fixed 3 s was once too short on a loaded machine: the
        # controller had sent nothing before it was killed), then a second for their subscriptions.
        assert wait_until(lambda: all(f'{n} ready' in g.log(n) for n in ('plant', 'predictor', 'controller')), 60), \
            {n: g.log(n)[-500:] for n in ('plant', 'predictor', 'controller')}
        time.sleep(1.0)
        g.start('player')
        time.sleep(8.0)                     # about 160 s of the route
        g.kill('controller')                # SIGKILL: no goodbye on DDS
        time.sleep(8.0)
        g.start('controller')               # a new controller process takes over
        g.wait('player', 120)
        time.sleep(3.0)                     # let the plant and controller work off their queues
    finally:
        g.stop_all()
    res = load_results(g.bag_out)
    plant, cmd = res['plant'], res['command']
    t_cmd = np.asarray(cmd['t_s'])
    gaps = np.flatnonzero(np.diff(t_cmd) > 3.0)
    assert gaps.size >= 1, 'no gap in the commands: the controller was not killed'
    t_last = t_cmd[gaps[0]]                 # last command of the killed controller
    t_back = t_cmd[gaps[0] + 1]             # first command of the restarted one
    tp = np.asarray(plant['t_s'])
    fb = np.asarray(plant['fallback_active'], dtype=bool)
    after = np.flatnonzero((tp > t_last) & fb)
    assert after.size, 'the plant never fell back after the controller died'
    # a plant state stamped t_k+1 reports the step [t_k, t_k+1]: the fallback ran from t_k on
    fallback_from = tp[after[0] - 1]
    assert fallback_from - t_last <= 2.0 + 1e-6, f'fallback from {fallback_from - t_last:.1f} s after the last command'
    reasons = {r for r, f in zip(load_reasons(g.bag_out), fb) if f}
    assert any('stale' in r for r in reasons), reasons
    # The plant's own record of when the fallback ended (the recorder may match the restarted
    # controller's publisher seconds after the plant does, so its first recorded command is later).
    end = after[0] + np.argmax(~fb[after[0]:]) if (~fb[after[0]:]).any() else len(fb)
    assert end < len(fb), 'the restarted controller never took over'
    t_end = tp[end]
    assert t_end - t_last > 60.0, f'the fallback lasted only {t_end - t_last:.0f} s of an about 160 s outage'
    assert np.nanmax(plant['coolant_temp_degc'][after[0]:end]) < 100.0
    back = (tp > t_end + 2.0) & (tp < tp.max() - 3.0)   # (the last seconds: nodes being stopped)
    # At 20x real time a command is stale after 75 ms of wall time: on a loaded machine a process not
    # scheduled for up to 0.9 s delivers commands late, a fallback of a step or a few, before the kill
    # as after it (doc/sources.md "Executors"). A fallback step whose command the controller did send
    # (the recorder has the one of the step's start: late, not missing) is such a blip (measured: up
    # to 31 steps in a row at load 3); the restarted controller must hold control on all other steps
    # but 3 %, in episodes of at most 5 s.
    stamps = set(np.round(t_cmd, 3))
    sent = np.array([round(t - 1.0, 3) in stamps for t in tp])
    missing = back & fb & ~sent
    assert back.any() and missing.sum() <= 0.03 * back.sum(), (
        f'the restarted controller did not keep control ({missing.sum() / back.sum():.1%} fallback without '
        f'its command; {fb[back].mean():.1%} in all)')
    idx = np.flatnonzero(missing)
    episodes = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1) if idx.size else []
    assert all(tp[e[-1]] - tp[e[0]] <= 5.0 for e in episodes), [(tp[e[0]], tp[e[-1]]) for e in episodes]
    # The restarted controller's commands take over again:
    # - every command recorded after the outage is the restarted controller's own (its mode);
    modes = np.asarray(cmd['mode'])
    assert set(modes[t_cmd > t_last]) == {'rule_based'}, set(modes[t_cmd > t_last])
    # - the plant leaves its fallback within 100 s of route time (5 s of wall time at 20x) of the first
    #   command the recorder got from the restarted controller (measured: 28 s, the plant matching the
    #   new publisher 1.4 s of wall time after the recorder);
    assert t_end - t_back <= 100.0, f'the plant left its fallback {t_end - t_back:.0f} s after the restart'
    # - and runs on those commands from then on: a plant state stamped t_k+1 reports the step [t_k, t_k+1],
    #   driven by the latest command the plant had, the one of t_k or, where that came late, of t_k-1 (an
    #   older one is stale: fallback). All but blips of the plant's own steps after t_end carry that
    #   command's pump and fan speed (measured: 583 of 585). Judged are the steps whose two commands the
    #   recorder has: it may match the new controller later than the plant does (by 34 s once).
    commanded = {round(t, 3): (u1, u2) for t, u1, u2 in zip(t_cmd, cmd['pump_speed'], cmd['fan_speed'])}
    pump, fan = np.asarray(plant['pump_speed']), np.asarray(plant['fan_speed'])
    own = [k for k in np.flatnonzero((tp >= t_end) & (tp < tp.max() - 3.0) & ~fb)
           if round(tp[k] - 1.0, 3) in commanded and round(tp[k] - 2.0, 3) in commanded]

    def runs_on_a_command(k):
        # the pump at max(u1, its floor): u1 is the radiator's flow, the plant's pump control adds the floor
        return any((np.isclose(pump[k], u1) or pump[k] > u1) and np.isclose(fan[k], u2)
                   for u1, u2 in (commanded[round(tp[k] - lag, 3)] for lag in (1.0, 2.0)))
    applied = np.mean([runs_on_a_command(k) for k in own]) if own else 0.0
    assert len(own) > 100 and applied >= 0.95, f'{applied:.1%} of {len(own)} plant steps ran on the commands'


def load_reasons(bag):
    from aux_common import bagio
    return [m.fallback_reason for _, _, m in bagio.read_messages(bag, ['/plant/state'])]


def test_silent_predictor_makes_the_controller_fall_back_to_rule_based(short_hill_bag, tmp_path):
    import time
    # prediction_max_age_s 15 s: a short test
    g = Graph(short_hill_bag, tmp_path, graph_args(param=['controller:prediction_max_age_s:=15.0']),
              player_args=['--lockstep', '--progress', '--answer-topics', 'plant/state', 'controller/command',
                           # all three readers of vehicle/state (plant, predictor, recorder): with two, a slow
                           # predictor could miss the states until it was stopped, and publish nothing
                           '--wait-topics', 'vehicle/state', '--wait-subscribers', '3', '--wait-timeout-s', '120',
                           '--answer-timeout-s', '10'])
    try:
        g.start('recorder', 'plant', 'predictor', 'controller')
        g.start('player')
        import re

        def played_s():
            done = re.findall(r'\[play\] \d+/\d+ steps, t=(\d+) s', g.log('player'))
            return float(done[-1]) if done else -1.0
        # Stop the predictor once the route is under way (by the player's progress, about one line per
        # wall second: a fixed wall-clock wait raced the run, which can finish the 900 s route in 5 s).
        assert wait_until(lambda: played_s() >= 60.0, 120), g.log('player')[-2000:]
        assert played_s() < 600.0, 'the route was nearly over before the predictor could be stopped'
        g.procs['predictor'].send_signal(2)  # the predictor stops publishing
        g.wait('predictor', 30)
        g.wait('player', 300)
        time.sleep(1.0)
    finally:
        g.stop_all()
    from aux_common import bagio
    preds = [bagio.stamp_ns(m) / 1e9 for _, _, m in bagio.read_messages(g.bag_out, ['/predictor/prediction'])]
    status = [(bagio.stamp_ns(m) / 1e9, m) for _, _, m in bagio.read_messages(g.bag_out, ['/controller/status'])]
    t_last_pred = max(preds)
    stale = [t for t, m in status if m.fallback_active and 'stale prediction' in m.fallback_reason]
    assert stale, 'the controller never reported a stale prediction'
    assert t_last_pred < stale[0] <= t_last_pred + 15.0 + 1.0 + 1e-6
    res = load_results(g.bag_out)
    modes = np.array(res['command']['mode'])
    t_cmd = np.asarray(res['command']['t_s'])
    assert set(modes[t_cmd > stale[0]]) == {'fallback'}


def _lockstep(tmp, bag, extra_params, answer_timeout_s=0.15):
    # Short waits (the plant's command_wait_s, the player's answer_timeout_s), so that each lost message
    # costs little wall time; a solve that takes longer is bridged by the previous command's plan. (At
    # 50 ms instead of 0.15 s and 0.1 s the lossy run took 1.3 minutes less, but under load late answers
    # then counted as lost so often that its energy moved 5.4 % in one full -n 2 run.)
    g = Graph(bag, tmp, graph_args(param=extra_params),
              player_args=['--lockstep', '--answer-topics', 'plant/state', 'controller/command', '--wait-topics',
                           'vehicle/state', '--wait-subscribers', '2', '--wait-timeout-s', '120',
                           '--answer-timeout-s', str(answer_timeout_s), '--lagging-topics', 'recorder/progress',
                           '--lagging-period-s', str(PROGRESS_PERIOD_S)])   # as the graph's recorder reports
    try:
        g.start('recorder', 'plant', 'predictor', 'controller')
        g.start('player')
        assert g.wait('player', 600) == 0
        import time
        time.sleep(1.0)
    finally:
        g.stop_all()
    from aux_bringup.results import summary_from_results
    return summary_from_results(g.bag_out), g


def test_ten_percent_dropped_messages_keep_constraints_and_energy(bundled_bag, tmp_path):
    # On the first 30 minutes of sodertalje_norrkoping (the paper's control case): on a short route the
    # energy from the engine is a few seconds of charging, and a lost plant state that moves a re-solve
    # by one step changes it by tens of percent either way (measured on a 16-minute route: -2 %, -6 %,
    # -25 %). Here the engine charges steadily: in a lossy and a clean graph run over the whole route
    # (98 minutes) the energies agreed within 1.7 % after 1000 s, 0.7 % after 1800 s, 0.9 % at the end.
    from aux_bringup.run_route import main as run_route
    from aux_common.road_bag import read_road_bag
    from support.road_bags import write
    whole = read_road_bag(bundled_bag('sodertalje_norrkoping'), require_route=True)
    bag = tmp_path / 'sodertalje_norrkoping_1800s'
    write(bag, whole.route, whole.trace.slice(0, 1800))
    # The lossless reference is the in-process closed loop on the same bag and settings (run_route, as
    # test_graph runs it, which checks that the lockstep graph agrees with it: energy within 1 %; here
    # 1.073 kWh after 1800 s against the clean graph run's 1.066); a second, lossless graph run took
    # 110 s of the test's 490 s on the whole route.
    assert run_route(['--bag', str(bag), '--controller', 'optimal', '--predictor', 'oracle', '--time-budget-s', '30',
                      '--json', str(tmp_path / 'clean.json'), '--output', str(tmp_path / 'clean' / 'results')]) == 0
    clean = json.loads((tmp_path / 'clean.json').read_text())
    # With 10 % of messages lost on every link, a command goes missing at about 19 % of the steps (lost
    # on its way to the plant, or the plant state it answers lost on its way to the controller). Each
    # command carries the controller's plan for the next 10 s, and the plant bridges up to four missing
    # commands with it (command_timeout_s 4.5 s; the default 1.5 s, which the killed-controller test
    # uses, bridges one: fallback within 2 s of a dead controller). Two predictions lost in a row
    # (period 10 s) are bridged with prediction_max_age_s 35 s. These are the settings for a lossy link.
    common = ['plant:command_wait_s:=0.1', 'plant:command_timeout_s:=4.5', 'controller:prediction_max_age_s:=35.0']
    drops = common + ['plant:fault_drop_probability:=0.1', 'plant:fault_drop_topics:=[controller/command]',
                      'controller:fault_drop_probability:=0.1',
                      'controller:fault_drop_topics:=[plant/state,predictor/prediction]',
                      'predictor:fault_drop_probability:=0.1', 'predictor:fault_drop_topics:=[gps/fix]']
    lossy, g = _lockstep(tmp_path / 'lossy', bag, drops)
    # the faults did happen: the controller answered only the plant states it received (measured: 1608
    # commands of 1800 steps; 388 steps went on without an answer within the player's 0.15 s)
    n_clean, n_lossy = (len(load_results(tmp_path / k / 'results')['command']['t_s']) for k in ('clean', 'lossy'))
    assert n_lossy <= 0.95 * n_clean, (n_clean, n_lossy)
    # Compared with the charge left in the buffer put back (as the headline is): a lost command moves charging in
    # time, which the raw count books and the corrected one does not. Since the optimal plan prices cold running
    # it charges less in these 30 minutes, and the raw count moved by 7.8 % (0.471 against 0.508 kWh) where it
    # moved by 0.9 % before. The correction's kWh per unit of charge comes from the clean run (same plant).
    soc0, soc_end_lossy = 0.55, float(load_results(g.bag_out)['plant']['soc'][-1])
    kwh_per_soc = ((clean['energy_from_engine_soc_corrected_kwh'] - clean['energy_from_engine_kwh'])
                   / (soc0 - clean['soc_end']))
    e0 = clean['energy_from_engine_soc_corrected_kwh']
    e1 = lossy['energy_from_engine_kwh'] + kwh_per_soc * (soc0 - soc_end_lossy)
    assert abs(e1 - e0) <= 0.05 * e0, (e0, e1)
    assert lossy['constraint_violation_s'] <= clean['constraint_violation_s'] + 10.0, (clean, lossy)
    assert lossy['coolant_temp_c']['max'] < 100.0


def test_injected_solver_failure_falls_back_in_the_same_step_and_recovers(short_hill_bag, tmp_path):
    """
    Every solve in [150, 260) s fails (fault injection).

    The command of the failed solve's own step is already the fallback, each step retries, and optimal control is back
    at 260 s.
    """
    # No message is lost here: the long waits make each step wait for its command however loaded the machine.
    summary, g = _lockstep(tmp_path, short_hill_bag, ['controller:fault_kind:=fail', 'controller:fault_from_s:=150.0',
                                                      'controller:fault_until_s:=260.0', 'plant:command_wait_s:=10.0'],
                           answer_timeout_s=30.0)
    from aux_common import bagio
    cmds = [(bagio.stamp_ns(m), m.mode) for _, _, m in bagio.read_messages(g.bag_out, ['/controller/command'])]
    t0 = cmds[0][0]
    mode = {round((t - t0) / 1e9): m for t, m in cmds}
    status = [(round((bagio.stamp_ns(m) - t0) / 1e9), m) for _, _, m in bagio.read_messages(g.bag_out,
                                                                                            ['/controller/status'])]
    failed = [t for t, m in status if 'fault injected' in m.fallback_reason]
    assert failed, 'no injected failure reported'
    t_fail = failed[0]
    assert 150 <= t_fail < 260
    assert mode[t_fail] == 'fallback', "the failed solve's own step did not fall back"
    assert all(mode[t] == 'fallback' for t in range(t_fail, 260) if t in mode)
    assert mode[260] == 'optimal', 'optimal control did not return at the first step after the fault'
    later = [m for t, m in mode.items() if 262 <= t <= 900]
    assert later.count('optimal') >= 0.98 * len(later)
    assert summary['coolant_temp_c']['max'] < 100.0
