"""play and record as separate processes started through `ros2 run`, over real DDS."""
import signal
import subprocess
import time

import pytest
from rosbags.rosbag2 import Reader
from support.road_bags import write_plumbing_bag

pytestmark = [pytest.mark.slow, pytest.mark.processes]

TOPICS = ['route/profile', 'vehicle/state', 'vehicle/external_variables', 'gps/fix']


def raw_messages(path):
    out = {}
    with Reader(path) as reader:
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic.lstrip('/'), []).append((t, bytes(raw)))
    return out


def same_payload(got, want):
    """Equal CDR payloads; DDS may pad a payload to a multiple of 4 bytes with zeros."""
    return len(got) == len(want) and all(g[:len(w)] == w and not any(g[len(w):]) and len(g) - len(w) < 4
                                         for g, w in zip(got, want))


def start_player(src, rate):
    """Play the road bag at a rate once the recorder has subscribed to every topic."""
    return subprocess.Popen(['ros2', 'run', 'aux_bringup', 'play', str(src), '--rate', str(rate),
                             '--wait-topics', *TOPICS, '--wait-subscribers', '1'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop_player(play):
    play.send_signal(signal.SIGINT)
    play.communicate(timeout=20)


def start_recorder(out, *extra):
    proc = subprocess.Popen(['ros2', 'run', 'aux_bringup', 'record', '--output', str(out), '--topics', *TOPICS, *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return proc


def test_recorder_gets_every_played_message_byte_for_byte(tmp_path):
    """
    Every played message is in the bag, byte for byte, with its stamp as log time.

    The flush interval is far longer than the run, so no periodic flush writes anything: the bag is written by the
    recorder's close() on SIGINT alone.
    """
    src = tmp_path / 'road'
    counts = write_plumbing_bag(src, n_steps=80)['messages']
    played = sum(counts[t] for t in TOPICS)   # the player publishes its own /clock, not the bag's
    rec = start_recorder(tmp_path / 'rec', '--flush-interval-s', '1000')
    try:
        play = subprocess.run(['ros2', 'run', 'aux_bringup', 'play', str(src), '--rate', '200',
                               '--wait-topics', *TOPICS, '--wait-subscribers', '1'],
                              capture_output=True, text=True, timeout=60)
        assert play.returncode == 0, play.stderr
        assert f'published {played} messages' in play.stdout
        time.sleep(0.5)
        assert not list((tmp_path / 'rec').glob('*.mcap')), 'a flush came before close(): close() is not tested'
    finally:
        rec.send_signal(signal.SIGINT)
        out, _ = rec.communicate(timeout=20)
    assert rec.returncode == 0, out
    assert f'{played} messages' in out, out
    got, want = raw_messages(tmp_path / 'rec'), raw_messages(src)
    assert {t: len(got.get(t, [])) for t in TOPICS} == {t: counts[t] for t in TOPICS}
    for topic in TOPICS:
        assert same_payload([r for _, r in got[topic]], [r for _, r in want[topic]]), topic
        assert [t for t, _ in got[topic]] == [t for t, _ in want[topic]], topic  # stamps as log time


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_ctrl_c_or_sigterm_mid_run_leaves_a_readable_bag(tmp_path, sig):
    src = tmp_path / 'road'
    write_plumbing_bag(src, n_steps=200)
    rec = start_recorder(tmp_path / 'rec', '--flush-interval-s', '1.0')
    play = start_player(src, 40)
    try:
        # mid-run: once the recorder has flushed some of the 200 vehicle states (a fixed 4 s of wall time
        # was at times over before the player had started on a loaded machine: nothing recorded)
        deadline = time.monotonic() + 60
        while _flushed_count(tmp_path / 'rec') < 20 and time.monotonic() < deadline:
            time.sleep(0.05)
        rec.send_signal(sig)
        out, _ = rec.communicate(timeout=20)
    finally:
        stop_player(play)
    assert rec.returncode == 0, out
    # Its shutdown report counts what it received; the bag must hold exactly that: the tail received after the last
    # flush (up to 1 s, 40 steps at this rate) is written by close() alone.
    reported = dict(item.split('=') for item in out.split('[record] ')[-1].split(': ', 1)[1].split(', '))
    got, want = raw_messages(tmp_path / 'rec'), raw_messages(src)
    assert {t: len(got.get(t, [])) for t in TOPICS} == {t: int(reported['/' + t]) for t in TOPICS}, out
    n = len(got['vehicle/state'])
    assert 10 < n < 200, f'{n} vehicle states recorded'   # mid-run: the signal came before the player's end
    assert same_payload([r for _, r in got['vehicle/state']], [r for _, r in want['vehicle/state']][:n])


def _flushed_count(bag):
    import yaml
    try:
        meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    except (OSError, TypeError, KeyError, yaml.YAMLError):
        return 0
    return sum(t['message_count'] for t in meta['topics_with_message_count']
               if t['topic_metadata']['name'].lstrip('/') == 'vehicle/state')


def test_sigkill_keeps_everything_flushed(tmp_path):
    """After SIGKILL every closed segment is readable; only the unflushed tail (< one flush interval) is lost."""
    import os
    src = tmp_path / 'road'
    write_plumbing_bag(src, n_steps=400)
    out = tmp_path / 'rec'
    rec = start_recorder(out, '--flush-interval-s', '0.5')
    play = start_player(src, 50)
    try:
        deadline = time.monotonic() + 60
        while _flushed_count(out) < 60 and time.monotonic() < deadline:
            time.sleep(0.05)
        flushed = _flushed_count(out)
        assert flushed >= 60, 'the recorder flushed nothing within 60 s'
        child = subprocess.run(['pgrep', '-f', f'record --output {out}'], capture_output=True, text=True)
        for pid in (int(p) for p in child.stdout.split()):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        rec.wait(timeout=10)
    finally:
        stop_player(play)
    got, want = raw_messages(out), raw_messages(src)
    n = len(got['vehicle/state'])
    assert n >= flushed, f'{n} vehicle states readable after SIGKILL, {flushed} had been flushed'
    assert same_payload([r for _, r in got['vehicle/state']], [r for _, r in want['vehicle/state']][:n])


def test_signals_during_flushes_never_break_the_bag(tmp_path):
    """
    A signal during a segment's close still gives a clean exit and a readable bag.

    SIGINT or SIGTERM landing while the recorder closes a segment (flushing every 2 ms here, so most signals land in or
    near one) still gives exit code 0 and a readable bag with every message the recorder reported. Before the nodes' own
    signal handling, a KeyboardInterrupt raised inside a flush left a half-closed segment that the final close could not
    finish (seen in CI).
    """
    src = tmp_path / 'road'
    write_plumbing_bag(src, n_steps=2000)
    for k, sig in enumerate([signal.SIGINT, signal.SIGTERM] * 3):
        out = tmp_path / f'rec{k}'
        rec = start_recorder(out, '--flush-interval-s', '0.002')
        play = start_player(src, 400)
        try:
            deadline = time.monotonic() + 30
            while len(list(out.glob('*.mcap'))) < 5 and time.monotonic() < deadline:
                time.sleep(0.01)
            time.sleep(0.013 * k)
            rec.send_signal(sig)
            text, _ = rec.communicate(timeout=30)
        finally:
            stop_player(play)
        assert rec.returncode == 0, text
        got = raw_messages(out)
        reported = text.split('[record] ')[-1]
        assert f"/vehicle/state={len(got['vehicle/state'])}" in reported, (reported, {t: len(v) for t,
                                                                                      v in got.items()})


@pytest.mark.parametrize('lagging_period_s, late', [(5.0, 0), (0.0, 1)], ids=['player knows the period', 'not'])
def test_a_recorder_reporting_every_5_s_paces_a_lockstep_player(tmp_path, lagging_period_s, late):
    """
    A recorder that reports its progress once per 5 s paces a lockstep player told so.

    With --progress-period-s 5 the recorder reports once per 5 s of the states' time (80 states: at
    0, 5, ..., 75 s), which paces a lockstep player that lets it lag; at the end the player waits for the last
    step less the period it is told (79 - 5 s: in time), and without it for 79 s, which never comes (one late
    answer after its timeout). Every message is recorded either way.
    """
    src = tmp_path / 'road'
    counts = write_plumbing_bag(src, n_steps=80)['messages']
    rec = start_recorder(tmp_path / 'rec', '--progress-period-s', '5')
    try:
        play = subprocess.run(['ros2', 'run', 'aux_bringup', 'play', str(src), '--lockstep',
                               '--answer-topics', 'recorder/progress', '--lagging-topics', 'recorder/progress',
                               '--max-lag-steps', '20', '--lagging-period-s', str(lagging_period_s),
                               '--answer-timeout-s', '0.3', '--wait-topics', *TOPICS, '--wait-subscribers', '1'],
                              capture_output=True, text=True, timeout=90)
        assert play.returncode == 0, play.stderr
        assert f', {late} late answers' in play.stdout, play.stdout
        time.sleep(0.5)
    finally:
        rec.send_signal(signal.SIGINT)
        out, _ = rec.communicate(timeout=20)
    assert rec.returncode == 0, out
    got = raw_messages(tmp_path / 'rec')
    assert {t: len(got.get(t, [])) for t in TOPICS} == {t: counts[t] for t in TOPICS}
