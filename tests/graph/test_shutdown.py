"""A normal stop is quiet: Ctrl-C (SIGINT) or SIGTERM of `pneu launch` prints no FATAL and
no traceback in any node's output; the plant prints its summary, the recorder its counts.

Before the fix, the real-time plant's timer published after rclpy's signal handler had
shut the context down: FATAL "publisher's context is invalid" and a traceback.
"""
from __future__ import annotations

import signal

import pytest

pytest.importorskip('rclpy')

from tests.helpers.processes import Pneu  # noqa: E402

pytestmark = pytest.mark.ros

BAD = ('FATAL', 'Traceback', 'context is invalid')


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_a_stopped_realtime_graph_prints_no_fatal(tmp_path, signum):
    launch = Pneu('launch', '--record', str(tmp_path / 'stop.mcap'))
    try:
        assert launch.wait_for(lambda: launch.saw('valve a: commands arriving')
                               and launch.saw('valve b: commands arriving')
                               and launch.saw('recording to'), 90.0), launch.output()[-4000:]
    finally:
        launch.proc.send_signal(signum)
        status = launch.finish(60.0)
    out = launch.output()
    assert status == 130, out[-4000:]
    bad = [line for line in launch.lines if any(word in line for word in BAD)]
    assert not bad, '\n'.join(bad[:20])
    assert launch.saw('[pneu_plant] realtime summary:'), out[-3000:]
    assert launch.saw('[recorder] wrote'), out[-3000:]
