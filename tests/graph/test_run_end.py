"""The plant's end-of-run record and `pneu analyse`'s tail check, with real parts.

A lock-step graph (a process per node) runs 1 s and records it: the bag holds the
plant's one `RunEnd` (read back by the independent `mcap_ros2` reader: 1001 states per
axis, the last at 1 s, ended by its duration) and `pneu analyse` says "tail
complete".  The same bag copied by the project's writer without its last 150 states
per axis (what a recorder that stopped early leaves: no gap, no counted loss) says
"tail incomplete" with 150 missing, where the figures end, and refuses the figures
judged against the step's end; copied without the record (an old bag) it says "tail
not verifiable" and gives the figures as before.  A composed graph stopped by SIGTERM
mid-run records a record that says "stopped", and its bag's tail is complete.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip('rclpy')

from pneu_control.contract import (RUN_END_TOPIC, STATE_A_TOPIC, STATE_B_TOPIC,  # noqa: E402
                                   TOPICS_BY_NAME)
from pneu_twin.bag import BagWriter, read_topics  # noqa: E402
from pneu_twin.bag.cdr import decode_message  # noqa: E402
from pneu_interfaces.msg import RunEnd  # noqa: E402
from tests.helpers.processes import Pneu  # noqa: E402

pytestmark = pytest.mark.ros

DURATION_S = 1.0
N_STATES = 1001                 # states 0, 1 ms, ..., 1 s
CUT_STATES = 150                # the copy misses the states after 0.85 s
STATE_TOPICS = (STATE_A_TOPIC, STATE_B_TOPIC)


def run_end_messages(bag: Path) -> list:
    """The bag's RunEnd messages as decoded by mcap_ros2 (not our decoder)."""
    from mcap_ros2.reader import read_ros2_messages
    return [m.ros_msg for m in read_ros2_messages(str(bag), topics=[RUN_END_TOPIC])]


def state_stamps(bag: Path) -> dict[str, set[int]]:
    from mcap_ros2.reader import read_ros2_messages
    out: dict[str, set[int]] = {t: set() for t in STATE_TOPICS}
    for m in read_ros2_messages(str(bag), topics=list(STATE_TOPICS)):
        stamp = m.ros_msg.header.stamp
        out[m.channel.topic].add(stamp.sec * 10**9 + stamp.nanosec)
    return out


def analyse(bag: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-m', 'pneu_twin.cli', 'analyse', str(bag), *extra],
                          capture_output=True, text=True, timeout=120)


def copy_bag(source: Path, target: Path, keep) -> None:
    """``source`` rewritten by the project's writer with the messages ``keep(topic, data)``
    accepts, and the source's loss record (a recorder that saw no gap)."""
    from mcap.reader import make_reader
    losses = read_topics(source).losses
    with open(source, 'rb') as stream, BagWriter(target) as writer:
        added = set()
        for _schema, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            if channel.topic not in TOPICS_BY_NAME or not keep(channel.topic, message.data):
                continue
            if channel.topic not in added:
                writer.add_topic(channel.topic)
                added.add(channel.topic)
            writer.write(channel.topic, message.data, message.log_time, message.publish_time)
        writer.close(losses)


def stamp_ns(topic: str, data: bytes) -> int:
    fields = decode_message(TOPICS_BY_NAME[topic].msgtype, data)
    return int(fields['header.stamp.sec']) * 10**9 + int(fields['header.stamp.nanosec'])


@pytest.fixture(scope='module')
def recorded(tmp_path_factory) -> Path:
    bag = tmp_path_factory.mktemp('run_end') / 'step.mcap'
    run = Pneu('launch', '--sim-time', '--setpoint', '0.1', '--duration', str(DURATION_S),
               '--record', str(bag))
    status = run.finish(300.0)
    assert status == 0, run.output()
    return bag


def test_the_plant_records_what_it_published(recorded):
    (record,) = run_end_messages(recorded)
    assert (record.states_a, record.states_b) == (N_STATES, N_STATES)
    for last in (record.last_state_a, record.last_state_b):
        assert last.sec * 10**9 + last.nanosec == int(DURATION_S * 1e9)
    assert (record.header.stamp.sec, record.header.stamp.nanosec) == (1, 0)
    assert record.ended == RunEnd.ENDED_DURATION and record.unpublished_states == 0
    assert record.period == 1e-3 and record.header.frame_id.startswith('pneu_run:')
    # what it says is what the bag holds
    stamps = state_stamps(recorded)
    assert all(len(s) == N_STATES and max(s) == 10**9 for s in stamps.values())


def test_a_complete_run_says_tail_complete(recorded):
    done = analyse(recorded)
    assert done.returncode == 0, done.stderr
    assert (f'tail complete: the plant published {N_STATES} states per axis (duration '
            f'reached), all {N_STATES} in the bag') in done.stdout
    tail = json.loads(analyse(recorded, '--json').stdout)['tail']
    assert tail['status'] == 'complete' and tail['missing_after_last'] == {'a': 0, 'b': 0}
    assert tail['published'] == tail['recorded'] == {'a': N_STATES, 'b': N_STATES}


def test_a_bag_missing_its_last_states_says_incomplete_and_refuses_the_end_figures(
        recorded, tmp_path):
    cut = tmp_path / 'cut.mcap'
    last_kept_ns = int((DURATION_S - CUT_STATES * 1e-3) * 1e9)
    copy_bag(recorded, cut, lambda topic, data: topic not in STATE_TOPICS
             or stamp_ns(topic, data) <= last_kept_ns)
    assert all(max(s) == last_kept_ns for s in state_stamps(cut).values())
    done = analyse(cut, '--json')
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    tail = result['tail']
    assert tail['status'] == 'incomplete'
    assert tail['missing_after_last'] == {'a': CUT_STATES, 'b': CUT_STATES}
    assert tail['recorded'] == {'a': N_STATES - CUT_STATES, 'b': N_STATES - CUT_STATES}
    assert tail['covered_until_s'] == pytest.approx(last_kept_ns / 1e9, abs=1e-12)
    assert f'{CUT_STATES} states published after the last recorded one are missing' in \
        tail['line'] and 'up to t = 0.850 s of 1.000 s' in tail['line']
    assert 'tail incomplete' in done.stderr         # said on stderr too
    # the losses the recorder counted see nothing: only the tail check does
    assert all(v['lost'] == 0 for k, v in result['losses'].items() if k in STATE_TOPICS)
    (step,) = result['steps']
    for name in ('total', 'a', 'b'):
        figures = step[name]
        assert figures['settling_time_s'] is None and figures['final_m'] is None
        assert figures['peak_m'] is None and figures['overshoot_pct'] is None
    assert step['warnings'][0] == tail['line']
    assert any('settling time: the recording misses the run' in w for w in step['warnings'])
    # the table shows it as a warning, and the streamed and whole reads agree
    table = analyse(cut).stdout
    assert 'WARNING: tail incomplete' in table
    whole = analyse(cut, '--json', '--plot', str(tmp_path / 'cut.png'))
    assert json.loads(whole.stdout) == result


def test_a_bag_without_the_record_is_not_verifiable_and_keeps_its_figures(recorded, tmp_path):
    old = tmp_path / 'old.mcap'
    copy_bag(recorded, old, lambda topic, data: topic != RUN_END_TOPIC)
    done = analyse(old, '--json')
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result['tail']['status'] == 'not verifiable'
    assert 'no end-of-run record' in result['tail']['line']
    assert 'tail not verifiable' in analyse(old).stdout
    complete = json.loads(analyse(recorded, '--json').stdout)
    assert result['steps'] == complete['steps']       # the figures are the same


def test_a_composed_graph_stopped_mid_run_records_stopped_and_a_complete_tail(tmp_path):
    bag = tmp_path / 'stopped.mcap'
    run = Pneu('launch', '--sim-time', '--setpoint', '0.1', '--duration', '60',
               '--record', str(bag), '--composed')
    try:
        assert run.wait_for(lambda: run.saw('publishing state 0') and bag.exists()
                            and bag.stat().st_size > 20_000, 120.0), run.output()
        run.proc.send_signal(signal.SIGTERM)
        status = run.finish(60.0)
    finally:
        if run.proc.poll() is None:
            run.proc.kill()
    assert status == 130, run.output()
    (record,) = run_end_messages(bag)
    assert record.ended == RunEnd.ENDED_STOPPED
    stamps = state_stamps(bag)
    assert record.states_a == len(stamps[STATE_A_TOPIC]) > 100
    last = record.last_state_a
    assert last.sec * 10**9 + last.nanosec == max(stamps[STATE_A_TOPIC])
    tail = json.loads(analyse(bag, '--json').stdout)['tail']
    assert tail['status'] == 'complete' and tail['ended'] == 'stopped', tail
