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

import pytest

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


DISARMED = textwrap.dedent(f'''
    import sys, time
    from pneu_control.runtime import StopSignals
    stop = StopSignals('clean_node', watchdog_on_signal=False)
    stop.cleanup_started()        # armed: the deadline runs
    stop.restore()
    stop.cleanup_finished()       # the clean-up completed: disarmed
    print('ready', flush=True)
    time.sleep(4 * {DEADLINE_S} + 4.0 + 0.5)   # past the default 4 s deadline, too
    print('alive', flush=True)
''')


def test_a_clean_up_that_completed_disarms_the_watchdog():
    proc = _start(DISARMED)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert 'alive' in out and 'still not stopped' not in err


# Two composed lock-step runs in one Python process, one after the other (the second
# records a bag), then the process lives on: 5 s after the first returned it is alive,
# past the 4 s stop deadline armed by the first run's clean-up.
TWO_COMPOSED = textwrap.dedent('''
    import os, sys, time
    from pneu_twin.domain import claim_domain
    lease = claim_domain()
    os.environ.update(lease.env())
    from pneu_twin.composed import run_composed
    from pneu_twin.graph_wiring import graph_for_params
    from pneu_twin.model.params import load_params
    params = load_params('paper')
    def specs(record=None):
        return graph_for_params(params, 'paper', sim_time=True, duration_s=0.2,
                                wait_for_setpoint=True, record=record)
    first = run_composed(specs(), setpoint_m=0.1, setpoint_stamp_ns=1, out=None)
    returned = time.monotonic()
    print('first', first.ended, flush=True)
    second = run_composed(specs(sys.argv[1]), setpoint_m=0.1, setpoint_stamp_ns=1, out=None)
    print('second', second.ended, second.recording[1].get('/pneu/a/state'), flush=True)
    while time.monotonic() < returned + 5.0:
        time.sleep(0.1)
    print('alive', round(time.monotonic() - returned, 1), flush=True)
''')


def test_two_composed_runs_in_one_process_and_it_lives_on(tmp_path):
    pytest.importorskip('rclpy')
    bag = tmp_path / 'second.mcap'
    proc = subprocess.run([sys.executable, '-c', TWO_COMPOSED, str(bag)], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, (proc.returncode, proc.stdout, proc.stderr[-3000:])
    lines = proc.stdout.splitlines()
    assert 'first done' in lines, proc.stdout
    second = next(line for line in lines if line.startswith('second '))
    # 0.2 s at 1 ms: states 0..200, state 0 possibly more than once
    assert second.split()[1] == 'done' and int(second.split()[2]) >= 201, second
    assert any(line.startswith('alive') for line in lines), proc.stdout
    assert 'still not stopped' not in proc.stderr
    from mcap.reader import make_reader
    with open(bag, 'rb') as stream:
        assert make_reader(stream).get_summary().statistics.message_count > 0
