"""run_graph's stop signals: Ctrl-C reaches it also when SIGINT came ignored from its parent."""
import signal
import subprocess
import sys

import pytest

CHILD = """
import os, signal, sys
from aux_bringup.graph import install_stop_handlers
assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN, 'the test needs SIGINT ignored at start'
install_stop_handlers()
try:
    os.kill(os.getpid(), getattr(signal, sys.argv[1]))
    signal.sigtimedwait([], 0)   # a bytecode boundary after the signal
    print('not interrupted')
except KeyboardInterrupt:
    print('interrupted')
"""


@pytest.mark.parametrize('sig', ['SIGINT', 'SIGTERM'])
def test_a_stop_signal_interrupts_run_graph_even_when_sigint_came_ignored(sig):
    # a non-interactive shell starts `cmd &` with SIGINT ignored, and Python keeps that disposition
    proc = subprocess.run([sys.executable, '-c', CHILD, sig], capture_output=True, text=True, timeout=60,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == 'interrupted'
