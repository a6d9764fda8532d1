"""A node whose clean-up hangs inside C code still ends after a stop signal.

The main thread is stuck where no Python signal handler can run (a second lock of a
pthread mutex it already holds: a futex wait, not interrupted by signals, as a hung
rmw call would be).  Without the watchdog the process would never end on SIGTERM;
with it, it ends ``STOP_DEADLINE_S`` after the signal with ``STOP_HUNG_EXIT``, one
warning line and the stuck thread's stack.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

from pneu_control.runtime import STOP_HUNG_EXIT

DEADLINE_S = 0.5

STUCK = textwrap.dedent(f'''
    import ctypes, sys
    from pneu_control.runtime import StopWatchdog
    watchdog = StopWatchdog('stuck_node', deadline_s={DEADLINE_S})
    import signal
    signal.signal(signal.SIGTERM, lambda *a: None)   # a Python handler, as StopSignals has
    libc = ctypes.CDLL(None)
    mutex = ctypes.create_string_buffer(64)          # zeroed = PTHREAD_MUTEX_INITIALIZER
    libc.pthread_mutex_lock(mutex)
    print('ready', flush=True)
    def stuck_in_c():
        libc.pthread_mutex_lock(mutex)               # never returns (default mutex type)
    stuck_in_c()
''')


def _start(script: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, '-c', script], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == 'ready'
    return proc


def test_a_stop_stuck_in_c_ends_with_the_hung_status_and_a_stack():
    proc = _start(STUCK)
    sent = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    waited = time.monotonic() - sent
    assert proc.returncode == STOP_HUNG_EXIT, err
    assert waited >= DEADLINE_S     # not before the deadline
    assert 'stuck_node: warning: still not stopped' in err
    assert 'stuck_in_c' in err      # the stack names where the main thread hung


def test_without_a_signal_or_clean_up_the_watchdog_stays_quiet():
    proc = _start(STUCK.replace("print('ready', flush=True)",
                                "print('ready', flush=True)\nimport time; time.sleep(3 * "
                                f"{DEADLINE_S}); print('alive', flush=True); sys.exit(0)"))
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert 'alive' in out
