"""A user's real-time session: launch the graph with a recorder, send a setpoint from
the command line, stop with SIGTERM, analyse the bag: one clock throughout."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from pneu_control.contract import SETPOINT_TOPIC, STATE_A_TOPIC, valve_topic
from pneu_twin.bag import read_run

rclpy = pytest.importorskip('rclpy')
from rclpy.node import Node  # noqa: E402

from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402

from pneu_interfaces.msg import CylinderState, ValveCommand  # noqa: E402


def pneu(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', 'pneu_twin.cli', *args], env=os.environ.copy(),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def spin_until(node: Node, condition, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
        if condition():
            return True
    return False


def recorder_listens(node: Node) -> bool:
    return any('recorder' in info.node_name
               for info in node.get_subscriptions_info_by_topic(SETPOINT_TOPIC))


def test_realtime_run_with_a_command_line_setpoint_is_recorded_and_analysable(tmp_path):
    bag = tmp_path / 'rt.mcap'
    launch = pneu('launch', '--record', str(bag))
    rclpy.init()
    watcher = Node('realtime_session_watcher')
    # the latest sample only: a watcher slower than 3 kHz of messages must not fall
    # behind a deep queue and judge the run by states seconds old
    latest = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    seen = {'a': 0, 'b': 0}
    x_a = [0.0]
    for axis in seen:
        watcher.create_subscription(ValveCommand, valve_topic(axis),
                                    lambda _m, a=axis: seen.__setitem__(a, seen[a] + 1), latest)
    watcher.create_subscription(CylinderState, STATE_A_TOPIC,
                                lambda m: x_a.__setitem__(0, m.position), latest)
    try:
        # both controllers answering (process start-up takes seconds on a loaded machine)
        assert spin_until(watcher, lambda: min(seen.values()) > 20, 60.0), seen
        # the recorder subscribes a moment after the controllers
        assert spin_until(watcher, lambda: recorder_listens(watcher), 60.0)
        setpoint = subprocess.run([sys.executable, '-m', 'pneu_twin.cli', 'setpoint', '0.1'],
                                  env=os.environ.copy(), capture_output=True, text=True,
                                  timeout=60)
        assert setpoint.returncode == 0, setpoint.stderr
        assert 'applied by the splitter' in setpoint.stdout
        moved = spin_until(watcher, lambda: x_a[0] > 0.05, 90.0)   # a starved graph is slow, not wrong
    finally:
        watcher.destroy_node()
        rclpy.try_shutdown()
        launch.send_signal(signal.SIGTERM)
        out, _ = launch.communicate(timeout=60)
    assert moved, f'x_a = {x_a[0]} m after 90 s; launch log:\n' + out[-6000:]
    assert launch.returncode == 130, out[-3000:]
    run = read_run(bag)
    assert run.setpoint.position_m.tolist() == [0.1]
    t_step = run.setpoint.t_s[0]
    # states and the setpoint are on the same (wall) clock: the step lies inside the run
    assert run.a.t_s[0] < t_step < run.a.t_s[-1]
    # stamps on the plant's 1 ms grid (float seconds near 1.8e9 s resolve 0.24 us); a
    # plant starved of CPU may leave periods unpublished (an overrun), never off-grid
    periods = np.diff(run.a.t_s) / 1e-3
    assert np.allclose(periods, np.round(periods), rtol=0, atol=5e-4) and periods.min() > 0.5
    assert np.median(periods) == pytest.approx(1.0, abs=5e-4)
    # the recording shows the move the watcher saw
    assert run.a.position_m[run.a.t_s > t_step].max() > 0.05
