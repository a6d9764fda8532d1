"""Setpoints reach the splitter, and `pneu setpoint` says so exactly when they did.

Real nodes in their own processes, the real `pneu setpoint` command; two busy CPU
loops beside the graph where the case is about load.  The splitter's log is the
independent witness: it logs every setpoint it applies.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.qos import QoSProfile, qos_profile_sensor_data  # noqa: E402

from pneu_control.contract import SETPOINT_TOPIC  # noqa: E402
from pneu_interfaces.msg import Setpoint  # noqa: E402
from pneu_twin.graph_wiring import graph_for_params  # noqa: E402
from pneu_twin.launcher import Launcher  # noqa: E402
from pneu_twin.model.params import load_params  # noqa: E402

from tests.helpers.graph import StateRecorder  # noqa: E402

pytestmark = pytest.mark.ros

# What `pneu setpoint --timeout 10` may take before it is a hang: its wait for the
# splitter's echo, then at most READERS_S for other readers to acknowledge
# (`LatchedSetpoint.wait_applied`'s default), plus the start of a Python process with
# rclpy and a DDS participant (measured with a 0.1 s timeout and no graph: 1.3 s idle,
# 3.0-3.6 s beside four busy loops on two cores), with room for a starved machine.
TIMEOUT_S = 10.0
READERS_S = 3.0
STARTUP_S = 10.0


def pneu_setpoint(value: str, *extra: str) -> tuple[subprocess.CompletedProcess, float]:
    start = time.monotonic()
    done = subprocess.run([sys.executable, '-m', 'pneu_twin.cli', 'setpoint', value, *extra],
                          env=os.environ.copy(), capture_output=True, text=True, timeout=120)
    return done, time.monotonic() - start


def realtime_graph() -> list:
    return graph_for_params(load_params('paper'), 'paper', sim_time=False)


def test_no_splitter_is_one_line_and_status_1():
    done, took = pneu_setpoint('0.1', '--timeout', '2')
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and 'no splitter' in lines[0], done.stderr
    assert os.environ['ROS_DOMAIN_ID'] in lines[0]
    assert took < 2 + STARTUP_S, took     # the timeout plus process start-up, not a hang


def test_every_setpoint_under_load_is_applied_and_reported(two_busy_loops):
    values = ['0.02', '0.05', '0.03', '0.08', '0.01']
    with Launcher(out=None) as launcher:
        launcher.start(realtime_graph())
        splitter = launcher['splitter']
        assert splitter.wait_for_line('reach [0,', 60.0), splitter.output()
        for value in values:
            done, took = pneu_setpoint(value, '--timeout', f'{TIMEOUT_S:g}')
            # exit 0 exactly when the splitter has it: its log is the witness
            assert done.returncode == 0, done.stderr
            # within the command's own budgets: not a hang (a loaded machine may use
            # most of them; 15 s flat failed at 19 s beside four busy loops)
            assert took < TIMEOUT_S + READERS_S + STARTUP_S, f'{value} m took {took:.1f} s'
            assert splitter.wait_for_line(f'setpoint {float(value):.6g} m ->', 5.0), \
                splitter.output()
        applied = [line for line in splitter.lines if ' m -> a ' in line]
    # each applied once: a setpoint delivered through both subscriptions is taken once
    assert len(applied) == len(values), applied


@pytest.mark.parametrize('profile', ['default', 'sensor_data'])
def test_a_conventional_client_drives_the_twin(profile):
    """A client with ROS's default QoS (reliable, volatile, depth 10) or the sensor-data
    profile (best effort) moves the cylinders like `pneu setpoint` does."""
    qos = QoSProfile(depth=10) if profile == 'default' else qos_profile_sensor_data
    watcher = StateRecorder(f'conventional_client_{profile}')
    try:
        with Launcher(out=None) as launcher:
            launcher.start(realtime_graph())
            pub = watcher.node.create_publisher(Setpoint, SETPOINT_TOPIC, qos)
            assert watcher.spin_until(lambda: pub.get_subscription_count() >= 1, 60.0)
            assert launcher['splitter'].wait_for_line('reach [0,', 60.0)
            msg = Setpoint()
            msg.position = 0.05     # unstamped, as `ros2 topic pub` sends it
            applied = launcher['splitter']

            def republish_until_applied() -> None:
                # a best-effort sample may be lost on the way: a client of that kind
                # repeats; a reliable one is published once and must arrive
                if profile == 'sensor_data' and not applied.wait_for_line('setpoint 0.05', 0):
                    pub.publish(msg)
            pub.publish(msg)
            assert watcher.spin_until(lambda: applied.wait_for_line('setpoint 0.05 m ->', 0),
                                      30.0, republish_until_applied), applied.output()
            states = watcher.recording.states['a']
            assert watcher.spin_until(lambda: bool(states) and
                                      states[max(states)][0] > 0.03, 30.0)
    finally:
        watcher.close()
