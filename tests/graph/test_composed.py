"""The composed graph (`pneu launch --composed`): every node in one process, one executor.

The same lock-step scenario, recorded, once composed and once with a process per
node: the two bags hold the same states, every sample, and both equal the offline
closed loop (`pneu simulate`'s `simulate`).  The bags are read by the independent
`mcap_ros2` reader.  A composed graph stopped by SIGTERM mid-run prints its summaries,
exits 130 and leaves a complete bag: readable with its summary, every state from 0
to where the plant stopped, nothing lost; and a composed graph refuses to run beside
another twin on its domain, like the processes.
"""
from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('rclpy')

from tests.helpers.processes import Pneu  # noqa: E402
from pneu_control.contract import STATE_A_TOPIC, STATE_B_TOPIC  # noqa: E402
from pneu_twin.model.closed_loop import StepScenario, simulate  # noqa: E402
from pneu_twin.model.params import load_params  # noqa: E402

pytestmark = pytest.mark.ros

DURATION_S = 1.0
N_STEPS = int(round(DURATION_S / 1e-3))
STATE_COLUMNS = {'a': (0, 1, 2, 3), 'b': (5, 6, 7, 8)}   # x, v, P1, P2 in simulate().states
STATE_TOPICS = (STATE_A_TOPIC, STATE_B_TOPIC)


def bag_states(bag: Path) -> dict[str, dict[int, tuple[float, ...]]]:
    """States per axis, stamp [ns] -> (x, v, P_cap, P_rod), decoded by mcap_ros2.

    A stamp seen twice (state 0 is republished until answered) must carry the same
    values.
    """
    from mcap_ros2.reader import read_ros2_messages
    states: dict[str, dict[int, tuple[float, ...]]] = {'a': {}, 'b': {}}
    for m in read_ros2_messages(str(bag), topics=list(STATE_TOPICS)):
        msg = m.ros_msg
        t_ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        values = (msg.position, msg.velocity, msg.pressure_cap, msg.pressure_rod)
        axis = m.channel.topic.split('/')[2]
        assert states[axis].setdefault(t_ns, values) == values, (axis, t_ns)
    return states


def as_array(states: dict[int, tuple[float, ...]], n_steps: int) -> np.ndarray:
    """(n_steps + 1, 4): the states at 0, 1 ms, ... n_steps ms, none missing."""
    missing = [k for k in range(n_steps + 1) if k * 10**6 not in states]
    assert not missing, f'{len(missing)} states missing, first {missing[:5]}'
    return np.array([states[k * 10**6] for k in range(n_steps + 1)])


def launch(bag: Path, *extra: str, duration_s: float = DURATION_S) -> Pneu:
    return Pneu('launch', '--sim-time', '--setpoint', '0.1', '--duration', str(duration_s),
                '--record', str(bag), *extra)


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """The same scenario composed and as processes (one after the other, same domain)."""
    folder = tmp_path_factory.mktemp('composed')
    runs = {}
    for mode, extra in (('composed', ('--composed',)), ('processes', ())):
        bag = folder / f'{mode}.mcap'
        run = launch(bag, *extra)
        status = run.finish(300.0)
        runs[mode] = (bag, status, run.output())
    return runs


@pytest.fixture(scope='module')
def reference():
    return simulate(load_params('paper'),
                    StepScenario(setpoint_m=0.1, duration_s=DURATION_S, t_step_s=0.0))


def test_composed_run_ends_cleanly_with_its_summaries(bags):
    bag, status, out = bags['composed']
    assert status == 0, out
    assert f'{N_STEPS} steps to t = {DURATION_S:.6f} s' in out, out
    assert 'stale commands 0' in out
    assert '[launch] scenario done' in out
    # the recorder's counts, nothing lost
    for topic in STATE_TOPICS:
        line = next(line for line in out.splitlines() if f'[recorder] {topic}' in line)
        assert ' 0 lost' in line and '0 missing by header stamps' in line, line
    assert 'Traceback' not in out and 'did not stop' not in out, out


def test_composed_and_processes_record_the_same_states_and_equal_simulate(bags, reference):
    for mode in ('composed', 'processes'):
        assert bags[mode][1] == 0, bags[mode][2]
    composed = bag_states(bags['composed'][0])
    processes = bag_states(bags['processes'][0])
    for axis, columns in STATE_COLUMNS.items():
        got_composed = as_array(composed[axis], N_STEPS)
        got_processes = as_array(processes[axis], N_STEPS)
        # every sample, to the bit
        assert np.array_equal(got_composed, got_processes), axis
        assert sorted(composed[axis]) == sorted(processes[axis])
        want = reference.states[:, list(columns)]
        np.testing.assert_array_equal(got_composed, want)


def test_clock_ticks_every_10_ms_of_sim_time_in_both_bags(bags):
    """/clock (contract.CLOCK_PERIOD_S): t = 0, every 10 ms and the last step, in order."""
    from mcap_ros2.reader import read_ros2_messages
    from pneu_control.contract import CLOCK_PERIOD_S, CLOCK_TOPIC
    every_ns = int(round(CLOCK_PERIOD_S * 1e9))
    want = list(range(0, N_STEPS * 10**6 + 1, every_ns))
    for mode in ('composed', 'processes'):
        ticks = [m.ros_msg.clock.sec * 10**9 + m.ros_msg.clock.nanosec
                 for m in read_ros2_messages(str(bags[mode][0]), topics=[CLOCK_TOPIC])]
        # state 0 (and so its tick) may be republished until both controllers answer it,
        # and the recorder waits for the state readers only, so tick 0 may be missed
        assert set(ticks) - {0} == set(want[1:]) and ticks == sorted(ticks), (mode, ticks[:5])


def test_composed_graph_stops_cleanly_on_sigterm_and_leaves_a_complete_bag(tmp_path, reference):
    from mcap.reader import make_reader

    bag = tmp_path / 'stopped.mcap'
    run = launch(bag, '--composed', duration_s=60.0)
    try:
        # mid-run: the plant has published state 0 and the recorder flushed a chunk
        # (its flush period is 0.5 s of steady time)
        assert run.wait_for(lambda: run.saw('publishing state 0')
                            and bag.exists() and bag.stat().st_size > 20_000, 120.0), \
            run.output()
        run.proc.send_signal(signal.SIGTERM)
        status = run.finish(60.0)
    finally:
        if run.proc.poll() is None:
            run.proc.kill()
    out = run.output()
    assert status == 130, out
    assert '[launch] interrupted' in out
    assert '[plant] lockstep summary' in out and '[recorder] wrote' in out, out
    assert 'Traceback' not in out and 'still not stopped' not in out, out
    with open(bag, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics.message_count > 0   # footer written
    states = bag_states(bag)
    last = max(states['a'])
    assert max(states['b']) == last
    n_steps = last // 10**6
    assert 100 < n_steps < 60_000, n_steps       # stopped mid-run, after some motion
    for axis, columns in STATE_COLUMNS.items():
        got = as_array(states[axis], n_steps)
        assert sorted(states[axis]) == [k * 10**6 for k in range(n_steps + 1)]
        # the run so far is the offline loop's (which runs 1 s: compare what it covers)
        k = min(n_steps, N_STEPS)
        np.testing.assert_array_equal(got[:k + 1], reference.states[:k + 1, list(columns)])
    for topic in STATE_TOPICS:
        line = next(line for line in out.splitlines() if f'[recorder] {topic}' in line)
        assert ' 0 lost' in line and '0 missing by header stamps' in line, line


def test_composed_graph_refuses_to_start_beside_another_twin(tmp_path):
    """A real-time composed twin runs; a second composed launch on its domain is refused."""
    domain = os.environ['ROS_DOMAIN_ID']
    first = Pneu('launch', '--composed')
    try:
        assert first.wait_for(lambda: first.saw('realtime: preset'), 120.0), first.output()
        second = Pneu('launch', '--composed', '--record', str(tmp_path / 'second.mcap'))
        status = second.finish(120.0)
        assert status == 1, second.output()
        errors = [line for line in second.lines if line.startswith('[launch] error:')]
        assert len(errors) == 1 and f'ROS_DOMAIN_ID {domain}' in errors[0], second.output()
        assert not (tmp_path / 'second.mcap').exists()
        first.proc.send_signal(signal.SIGINT)
        assert first.finish(60.0) == 130, first.output()
        assert '[plant] realtime summary' in first.output()
    finally:
        if first.proc.poll() is None:
            first.proc.kill()
