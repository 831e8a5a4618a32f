"""
run_graph's stop sequence (aux_bringup.graph.stop) on plain Python processes: no ROS.

The nodes are signalled together, so the stop phase takes the slowest node's time, not the sum; a
process that ignores SIGINT and SIGTERM is killed; one already gone is skipped.
"""
import subprocess
import sys
import time

import pytest

from aux_bringup.graph import stop

pytestmark = pytest.mark.processes

# On SIGINT: write <dir>/<name>.sigint, then wait (at most 20 s) for <dir>/<other>.sigint; exit 0 if
# it came (the other process was signalled while this one still ran), 1 if not.
WAITS_FOR_OTHER = r"""
import pathlib, signal, sys, time
d, name, other = pathlib.Path(sys.argv[1]), sys.argv[2], sys.argv[3]
def on_sigint(*_):
    (d / f'{name}.sigint').write_text('')
    end = time.monotonic() + 20.0
    while time.monotonic() < end:
        if (d / f'{other}.sigint').exists():
            sys.exit(0)
        time.sleep(0.01)
    sys.exit(1)
signal.signal(signal.SIGINT, on_sigint)
(d / f'{name}.ready').write_text('')
while True:
    time.sleep(0.05)
"""

IGNORES_SIGNALS = r"""
import pathlib, signal, sys, time
signal.signal(signal.SIGINT, signal.SIG_IGN)
signal.signal(signal.SIGTERM, signal.SIG_IGN)
pathlib.Path(sys.argv[1], sys.argv[2] + '.ready').write_text('')
while True:
    time.sleep(0.05)
"""


def _start(tmp_path, script, *names):
    procs = {}
    for name, other in names:
        procs[name] = subprocess.Popen([sys.executable, '-c', script, str(tmp_path), name, other])
    end = time.monotonic() + 60.0
    while not all((tmp_path / f'{n}.ready').exists() for n in procs):
        assert time.monotonic() < end, 'the test processes did not start'
        time.sleep(0.02)
    return procs


def test_the_named_processes_get_sigint_together(tmp_path):
    # Signalled one after the other, the first would wait for the second's SIGINT in vain and exit 1.
    procs = _start(tmp_path, WAITS_FOR_OTHER, ('a', 'b'), ('b', 'a'))
    took = stop(procs, ['a', 'b'])
    assert {n: p.returncode for n, p in procs.items()} == {'a': 0, 'b': 0}
    assert set(took) == {'a', 'b'} and all(s >= 0 for s in took.values())


def test_a_process_deaf_to_sigint_and_sigterm_is_killed_and_a_gone_one_skipped(tmp_path, capsys):
    procs = _start(tmp_path, IGNORES_SIGNALS, ('deaf', ''))
    gone = subprocess.Popen([sys.executable, '-c', 'pass'])
    gone.wait()
    procs['gone'] = gone
    took = stop(procs, ['deaf', 'gone', 'absent'], timeout_s=0.2, term_timeout_s=0.2)
    assert procs['deaf'].returncode == -9          # SIGKILL
    assert set(took) == {'deaf'}
    assert 'run_graph: deaf did not stop on SIGINT and SIGTERM; killed' in capsys.readouterr().err
