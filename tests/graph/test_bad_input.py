"""Bad input to the real nodes: setpoints, start-up parameters, stale lock-step commands.

Each is refused with a clear log or error, and the graph keeps running.
"""
from __future__ import annotations

import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.duration import Duration  # noqa: E402

from tests.helpers.graph import STATE_COLUMNS, StateRecorder, run_lockstep  # noqa: E402
from pneu_control.contract import SETPOINT_TOPIC, axis_setpoint_topic, valve_topic  # noqa: E402
from pneu_control.qos import SETPOINT_QOS, VALVE_QOS  # noqa: E402
from pneu_control.stamps import set_stamp  # noqa: E402
from pneu_interfaces.msg import Setpoint, ValveCommand  # noqa: E402
from pneu_twin.graph_wiring import NodeSpec  # noqa: E402
from pneu_twin.launcher import Launcher  # noqa: E402
from pneu_twin.model.closed_loop import StepScenario, simulate  # noqa: E402
from pneu_twin.model.params import load_params  # noqa: E402

pytestmark = pytest.mark.ros


def test_splitter_refuses_bad_setpoints_and_keeps_the_last():
    recorder = StateRecorder('bad_setpoint_test')
    node = recorder.node
    got = {'a': [], 'b': []}
    for axis in got:
        node.create_subscription(Setpoint, axis_setpoint_topic(axis),
                                 lambda m, a=axis: got[a].append(m.position), SETPOINT_QOS)
    pub = node.create_publisher(Setpoint, SETPOINT_TOPIC, SETPOINT_QOS)
    try:
        with Launcher(out=None) as launcher:
            launcher.start([NodeSpec('splitter', 'pneu_control.splitter_node')])
            splitter = launcher['splitter']
            assert recorder.spin_until(lambda: pub.get_subscription_count() > 0, 60.0)

            def send(value: float) -> None:
                msg = Setpoint()
                msg.position = value
                pub.publish(msg)
                assert pub.wait_for_all_acked(Duration(seconds=5.0))

            send(0.1)
            assert recorder.spin_until(lambda: got['a'] and got['b'], 10.0)
            bad = [math.nan, math.inf, -math.inf, -0.01, 0.5]
            for value in bad:
                send(value)
            assert recorder.spin_until(
                lambda: sum('refused' in l for l in splitter.lines) == len(bad), 10.0), \
                splitter.output()
            recorder.spin_until(lambda: False, 0.3)
            assert splitter.returncode is None
            refusals = [l for l in splitter.lines if 'refused' in l]
            for line in refusals:
                assert 'setpoint position' in line and '[0.0, 0.3333333333333333]' in line, line
                assert 'the setpoint stays (0.1 m)' in line, line
            assert got == {'a': [pytest.approx(0.09)], 'b': [pytest.approx(0.01)]}
    finally:
        recorder.close()


BAD_PARAMETERS = [
    ('pneu_twin.plant_node', 'period_s', '0.0', '(0.0, 1.0]'),
    ('pneu_twin.plant_node', 'period_s', '2.0', 'Max: 1.0'),
    ('pneu_twin.plant_node', 'mode', 'fast', 'lockstep, realtime'),
    ('pneu_twin.plant_node', 'command_timeout_s', '-1.0', 'Min: 0.0'),
    ('pneu_twin.plant_node', 'initial_position_a_m', '0.5', '[0.0, 0.3]'),
    ('pneu_twin.plant_node', 'preset', 'no_such_preset', 'paper'),
    ('pneu_control.controller_node', 'gain_v_per_m', '0.0', '(0.0, 1000000.0]'),
    ('pneu_control.controller_node', 'axis', 'c', "'a' or 'b'"),
    ('pneu_control.splitter_node', 'ratio_a', '1.0', '(0, 1)'),
]


def test_out_of_range_parameters_refused_at_startup():
    procs = [(module, name, text, subprocess.Popen(
        [sys.executable, '-m', module, '--ros-args', '-p', f'{name}:={value}'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=os.environ.copy()))
        for module, name, value, text in BAD_PARAMETERS]
    for module, name, text, proc in procs:
        out, _ = proc.communicate(timeout=90)
        assert proc.returncode != 0, (module, name, out)
        error = [l for l in out.splitlines() if 'error:' in l]
        assert error, out
        assert name.split('_m')[0].split('_a')[0] in error[0] and text in error[0], error[0]


def test_stale_lockstep_commands_are_ignored_and_logged():
    duration = 0.3

    def inject(recorder: StateRecorder):
        pub = recorder.node.create_publisher(ValveCommand, valve_topic('a'), VALVE_QOS)
        last = [0.0]

        def every() -> None:
            if time.monotonic() - last[0] < 0.02:
                return
            last[0] = time.monotonic()
            for stamp_ns, volts in ((999 * 10**9, 10.0), (500_000, 0.0)):
                msg = ValveCommand()
                msg.voltage = volts
                set_stamp(msg.state_stamp, stamp_ns)
                pub.publish(msg)
        return every

    # the test is a second publisher of /pneu/a/valve on purpose: the plant and
    # controller a must not take it for another twin
    run = run_lockstep(duration, during=inject,
                       node_parameters={'plant': {'check_graph': False},
                                        'controller_a': {'check_graph': False}})
    plant = run.logs['plant']
    assert run.plant_rc == 0, plant
    assert 'ignored stale command on /pneu/a/valve: state_stamp 999.000000 s' in plant or \
        'ignored stale command on /pneu/a/valve: state_stamp 0.000500 s' in plant, plant
    assert 'stale commands 0,' not in plant
    reference = simulate(load_params('paper'),
                         StepScenario(setpoint_m=0.1, duration_s=duration, t_step_s=0.0))
    n = int(round(duration * 1e3))
    for axis, columns in STATE_COLUMNS.items():
        np.testing.assert_allclose(run.recording.array(axis, n),
                                   reference.states[:, list(columns)], rtol=1e-12, atol=1e-12)


def test_pneu_launch_exits_nonzero_when_a_node_dies():
    """A plant refusing its period ends the launch with status 1; the others are stopped."""
    proc = subprocess.run(
        [sys.executable, '-m', 'pneu_twin.cli', 'launch', '--sim-time', '--period', '2.0',
         '--duration', '1'], capture_output=True, text=True, timeout=120, env=os.environ.copy())
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert 'plant: error' in proc.stdout and 'period_s' in proc.stdout, proc.stdout
    assert '[launch] plant exited with status 1' in proc.stdout
    # (the other nodes may still be starting when they are told to stop; the launcher
    # then escalates to SIGTERM/SIGKILL, which is what it is for)


def test_pneu_setpoint_validates_before_sending():
    for value in ('nan', 'inf', '-0.01', '0.5', 'abc'):
        proc = subprocess.run([sys.executable, '-m', 'pneu_twin.cli', 'setpoint', value],
                              capture_output=True, text=True, timeout=60, env=os.environ.copy())
        assert proc.returncode == 2, (value, proc.stderr)
        assert 'pneu setpoint: error:' in proc.stderr, proc.stderr
