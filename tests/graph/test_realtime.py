"""Real-time mode over real DDS: plant time follows the wall clock; a dead controller's
valve is centred within the timeout of the last state it answered, and the other axis
goes on being answered.

The plant, both controllers and the splitter run as separate processes; this
process publishes a setpoint, records the states, and reads when the plant published
each state of B (the DDS source timestamp, the plant's own system clock).
"""
from __future__ import annotations

import os
import re
import signal
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')

from tests.helpers.graph import PublicationTimes, StateRecorder  # noqa: E402
from pneu_twin.graph_wiring import graph_for_params  # noqa: E402
from pneu_twin.launcher import Launcher  # noqa: E402
from pneu_twin.setpoint_client import LatchedSetpoint  # noqa: E402
from pneu_twin.model.params import load_params  # noqa: E402
from pneu_twin.plant_node import DEFAULT_COMMAND_TIMEOUT_S  # noqa: E402
from tests.helpers.dds_times import ReceptionTimes, shm_mappings  # noqa: E402

pytestmark = pytest.mark.ros

PERIOD_NS = 1_000_000
TIMEOUT_S = DEFAULT_COMMAND_TIMEOUT_S   # 0.1 s tripped with healthy controllers under load
WINDOW_S = 2.0
# the plant reads its steady clock, then the system clock for the stamps' origin
CLOCK_READ_S = 0.002
# A late tick publishes the last MAX_CATCH_UP (20) due states at once, so a healthy plant
# publishes a state up to 20 ms after its plant time, more if the tick itself is
# descheduled (two busy loops: up to LAG_MEASURED); a plant whose clock ran 5 % slow
# would lag 150 ms after the 3 s before the window, one that never caught up a starved
# start by the starvation throughout.
LAG_MEDIAN_S = 0.1
LAG_MAX_S = 0.5


def log_stamp_ns(line: str) -> int:
    """The system-clock time (ns) of a ROS log line ``[SEVERITY] [s.ns] [node]: ...``."""
    seconds, nanos = re.search(r'\[(\d+)\.(\d{9})\]', line).groups()
    return int(seconds) * 1_000_000_000 + int(nanos)


def test_realtime_period_and_command_timeout():
    params = load_params('paper')
    specs = graph_for_params(params, 'paper', sim_time=False,
                             plant_parameters={'command_timeout_s': TIMEOUT_S})
    recorder = StateRecorder('realtime_test')
    published = None
    setpoint = None
    try:
        with Launcher(out=None) as launcher:
            launcher.start(specs)
            setpoint = LatchedSetpoint(0.1, node_name='realtime_test_setpoint')
            plant, ctrl_b = launcher['plant'], launcher['controller_b']
            arrivals = recorder.recording.arrivals['b']
            assert recorder.spin_until(lambda: ctrl_b.wait_for_line('setpoint b', 0) and
                                       plant.wait_for_line('commands arriving', 0) and
                                       len(arrivals) > 0, 60.0), plant.output()
            # --- plant time follows the wall clock: the states published in 2 s of wall
            # time once both controllers answer.  Not the mean period of their arrivals
            # here: a plant catching up after a starved start rightly publishes faster
            # than the wall clock, with right stamps.
            published = PublicationTimes('b', 'realtime_test_publications')
            assert recorder.spin_until(lambda: published.drain() > 0, 30.0), 'no state of B'
            recorder.spin_until(lambda: False, 0.3)
            start_ns = time.time_ns()
            recorder.spin_until(lambda: False, WINDOW_S, every=published.drain)
            end_ns = time.time_ns()
            assert recorder.spin_until(lambda: published.drain() >= end_ns, 30.0)
            published.close()
            window = published.published_between(start_ns, end_ns)
            assert len(window) > 1, (f'{len(window)} states published in '
                                     f'{(end_ns - start_ns) * 1e-9:.3f} s', plant.output()[-3000:])
            stamps, lag_s = window[:, 0], (window[:, 1] - window[:, 0]) * 1e-9
            window_s = (end_ns - start_ns) * 1e-9     # WINDOW_S, more if this process starved
            report = (f'{len(window)} states published in {window_s:.3f} s, plant time behind '
                      f'the wall clock: min {lag_s.min() * 1e3:.2f} median '
                      f'{np.median(lag_s) * 1e3:.2f} max {lag_s.max() * 1e3:.2f} ms')
            print(report)
            # on the plant's grid, in order; a plant starved of CPU may leave periods
            # unpublished (an overrun: a gap, seen 0.55 s at load 8 on the 2 cores, then
            # the last 20 due states at once), never stamp off-grid
            steps = np.diff(stamps)
            assert np.all(steps % PERIOD_NS == 0) and steps.min() > 0, 'states on the 1 ms grid'
            # a state is published once due, never ahead of the wall clock ...
            assert lag_s.min() > -CLOCK_READ_S, report
            # ... and never far behind it
            assert np.median(lag_s) < LAG_MEDIAN_S, (report, plant.output()[-3000:])
            assert lag_s.max() < LAG_MAX_S, (report, plant.output()[-3000:])
            # --- a killed controller: its valve is centred within the timeout.  Timed by
            # the plant's own log stamp (its system clock), not by when this process reads
            # the line: beside two busy loops this process was seen starved for 2 s.  A
            # live B starved past the timeout (seen at load 9: two busy loops and other
            # work) has its valve rightly centred until its commands come back: kill it
            # while its commands are held, and take the first timeout after the kill.
            def b_lines() -> list[str]:
                return [l for l in list(plant.lines) if 'valve b: last command' in l or
                        'valve b: commands arriving' in l]
            assert recorder.spin_until(lambda: 'commands arriving' in (b_lines() or [''])[-1], 30.0), \
                plant.output()[-3000:]
            seen = len(b_lines())
            before_ns = time.time_ns()
            ctrl_b.signal(signal.SIGKILL)
            kill_ns = time.time_ns()    # this process may be descheduled around the kill
            assert recorder.spin_until(lambda: len(b_lines()) > seen, 30.0), plant.output()
            line = b_lines()[seen]
            assert 'valve b: last command' in line, line
            print(line)
            detected_s = (log_stamp_ns(line) - kill_ns) * 1e-9
            # the held command answered a state B received before it was killed (its
            # stamp: the plant time of that state, which is wall time) ...
            answered_ns = int(round(float(re.search(r'answered state_stamp ([\d.]+) s',
                                                    line).group(1)) * 1e9))
            assert answered_ns <= kill_ns + CLOCK_READ_S * 1e9, (before_ns, kill_ns, line)
            # ... and the plant judges a command's age by that stamp, not by when DDS or
            # its executor hands the command over (a plant backed up under load took the
            # commands B sent before dying up to 3.5 s after the kill and, timing them
            # from their receipt, centred the valve 4.6 s after it): so the valve is
            # centred TIMEOUT_S after that state, logged by a tick at most LAG_MAX_S late
            # (asserted above)
            assert detected_s < TIMEOUT_S + LAG_MAX_S, (detected_s, line, plant.output()[-3000:])
            # ... and the plant keeps running: A's plant time advances 0.3 s more (by
            # stamps, not by a count of states: a starved plant rightly leaves some
            # unpublished, and this process may read them late).  A liveness bound, not a
            # timing one (those are above): once, in a clean-clone CI run, this process's
            # reader got no 0.3 s of A's states within 5 s after B's SIGKILL, while the plant
            # went on logging (its A commands had stopped too: a delivery stall in DDS after
            # a killed participant, to be measured, see the session-14 note)
            a_arrivals = recorder.recording.arrivals['a']
            resumed_ns = a_arrivals[-1][0] + 300 * PERIOD_NS
            waited = time.monotonic()
            assert recorder.spin_until(lambda: a_arrivals[-1][0] >= resumed_ns, 30.0), \
                plant.output()[-3000:]
            print(f"A's plant time 0.3 s further {time.monotonic() - waited:.2f} s after the "
                  'timeout line was read')
            assert plant.returncode is None
            # the age is judged at the plant time of each step, so even a late tick that
            # integrates many periods centres the valve in the period the command expired
            age = float(line.split('last command ')[1].split(' s old')[0])
            assert TIMEOUT_S < age <= TIMEOUT_S + PERIOD_NS * 1e-9 + 1e-4, line
    finally:
        if setpoint is not None:
            setpoint.close()
        if published is not None:
            published.close()
        recorder.close()


def test_a_killed_controller_does_not_stall_the_other_axis(two_busy_loops):
    """SIGKILL controller B beside two busy loops: A's loop (plant -> A -> plant) goes on.

    The bound is the plant's own: valve A is centred when A's last command answers a
    state older than the command timeout, so A's loop must never be held up that long:
    no timeout of valve A after the kill, and no gap in A's states or commands as long
    as it, as this reader saw them (DDS reception times, taken in Fast DDS's receive
    thread: this process's own Python being starved does not count).  Healthy gaps
    beside two busy loops reach 0.35 s (README, the command timeout).  The graph runs on
    the transport ``PNEU_DDS_TRANSPORT`` asks for (:mod:`pneu_twin.dds`), checked here.
    ``benchmarks/bench_kill_stall.py`` has the distributions; at load 10-16 (two busy
    loops and other work on the 2 cores) gaps of seconds appeared with and without a
    kill, so this test is about a machine no busier than two busy loops make it.
    """
    params = load_params('paper')
    specs = graph_for_params(params, 'paper', sim_time=False,
                             plant_parameters={'command_timeout_s': TIMEOUT_S})
    times = ReceptionTimes('kill_isolation_test')
    setpoint = None
    try:
        with Launcher(out=None) as launcher:
            launcher.start(specs)
            setpoint = LatchedSetpoint(0.1, node_name='kill_isolation_setpoint')
            plant = launcher['plant']
            assert times.spin_until(lambda: plant.wait_for_line('valve a: commands arriving', 0)
                                    and plant.wait_for_line('valve b: commands arriving', 0)
                                    and times.count('state') > 0 and times.count('valve') > 0,
                                    60.0), plant.output()[-3000:]
            # the transport is the one asked for (PNEU_DDS_TRANSPORT, default shm): the
            # plant maps Fast DDS shared-memory files unless it runs on UDP only
            udp = os.environ.get('PNEU_DDS_TRANSPORT') == 'udp'
            assert (shm_mappings(plant.proc.pid) == 0) == udp, (udp, 'shared memory mapped?')
            times.spin_until(lambda: False, 1.0)
            kill_ns = time.time_ns()
            launcher['controller_b'].signal(signal.SIGKILL)

            def b_centred() -> bool:
                return any('valve b: last command' in l and log_stamp_ns(l) > kill_ns
                           for l in list(plant.lines))
            # B's valve is centred (the plant is stepping) and then the plant has had
            # one more timeout's worth of time in which A's could have been too
            assert times.spin_until(b_centred, 30.0), plant.output()[-3000:]
            times.spin_until(lambda: False, 2 * TIMEOUT_S)
            end_ns = time.time_ns()
            lines = list(plant.lines)
            assert plant.returncode is None
    finally:
        if setpoint is not None:
            setpoint.close()
        times.close()
    a_timeouts = [l for l in lines if 'valve a: last command' in l and log_stamp_ns(l) > kill_ns]
    state_gap_s = times.longest_gap_s('state', kill_ns, end_ns)
    valve_gap_s = times.longest_gap_s('valve', kill_ns, end_ns)
    report = (f"after B's kill ({(end_ns - kill_ns) * 1e-9:.1f} s watched): longest gap of A's "
              f'states {state_gap_s:.3f} s, of its commands {valve_gap_s:.3f} s')
    print(report)
    assert not a_timeouts, (report, a_timeouts)
    assert state_gap_s < TIMEOUT_S and valve_gap_s < TIMEOUT_S, (report, '\n'.join(lines[-40:]))
