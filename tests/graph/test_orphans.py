"""No orphans: the nodes end with their launcher, however it ends, and the bag stays readable.

A real-time `pneu launch --record` (plant, two controllers, splitter, recorder, each its
own process) is killed with SIGKILL (it cannot stop anything itself) or sent SIGHUP;
within 5 s no node process may be left, and the recorder must have closed its bag (a
complete MCAP with a summary, every message decoded by the independent `mcap_ros2`).
"""
from __future__ import annotations

import os
import signal
import time

import pytest

pytest.importorskip('rclpy')

from pneu_control.contract import STATE_A_TOPIC, STATE_B_TOPIC  # noqa: E402
from tests.helpers.processes import Pneu, alive, node_pids  # noqa: E402

pytestmark = pytest.mark.ros

NODES = 5
GONE_WITHIN_S = 5.0


def wait_until(condition, timeout_s: float, step_s: float = 0.05) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(step_s)
    return condition()


def topics_in_partial_bag(bag) -> set[str]:
    """Topics with at least one message in a bag still being written (read up to the
    last complete chunk, with the independent `mcap` reader)."""
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader
    channels: dict[int, str] = {}
    topics: set[str] = set()
    try:
        with open(bag, 'rb') as stream:
            for record in StreamReader(stream, skip_magic=False).records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message):
                    topics.add(channels.get(record.channel_id, '?'))
    except Exception:   # the end of a file still being written: what was read counts
        pass
    return topics


@pytest.mark.parametrize('signum', [signal.SIGKILL, signal.SIGHUP], ids=['SIGKILL', 'SIGHUP'])
def test_nodes_end_with_their_launcher(tmp_path, signum):
    bag = tmp_path / 'orphan.mcap'
    launch = Pneu('launch', '--record', str(bag))
    nodes: dict[int, str] = {}
    try:
        assert launch.wait_for(lambda: launch.saw('valve a: commands arriving')
                               and launch.saw('valve b: commands arriving')
                               and launch.saw('recording to'), 90.0), launch.output()[-4000:]
        nodes = node_pids(launch.proc.pid)
        assert len(nodes) == NODES, (nodes, launch.output()[-3000:])
        # the recorder has flushed chunks holding states (every 0.5 s) before the launcher
        # goes; it matches the plant's writers only once discovery found them (0.1-3 s)
        assert wait_until(lambda: bag.exists() and
                          {STATE_A_TOPIC, STATE_B_TOPIC} <= topics_in_partial_bag(bag),
                          30.0, step_s=0.2), launch.output()[-3000:]
        launch.proc.send_signal(signum)
        t0 = time.monotonic()
        gone = wait_until(lambda: not any(alive(pid) for pid in nodes), GONE_WITHIN_S)
        left = {pid: module for pid, module in nodes.items() if alive(pid)}
        assert gone, f'still running {time.monotonic() - t0:.1f} s after {signum.name}: {left}'
    finally:
        for pid in nodes:      # leave nothing behind for the next test
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
        status = launch.finish(30.0)
    if signum == signal.SIGHUP:
        assert status == 129, launch.output()[-3000:]    # stopped the nodes itself
    from mcap.reader import make_reader
    with open(bag, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics is not None, 'bag closed with a summary'
    counts = {summary.channels[cid].topic: n
              for cid, n in summary.statistics.channel_message_counts.items()}
    assert counts.get(STATE_A_TOPIC, 0) > 0, counts
    from mcap_ros2.reader import read_ros2_messages
    decoded = [m.ros_msg.position for m in read_ros2_messages(str(bag), topics=[STATE_A_TOPIC])]
    assert len(decoded) == counts[STATE_A_TOPIC], 'every recorded state decodes'
    assert all(0.0 <= x <= 0.3 for x in decoded), 'positions within the stroke of A'
