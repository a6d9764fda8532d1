"""Real-time mode over real DDS: the loop holds its period; a dead controller's valve is centred.

The plant, both controllers and the splitter run as separate processes; this
process publishes a setpoint and records the states with their arrival times.
"""
from __future__ import annotations

import signal
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')

from graph_helpers import StateRecorder  # noqa: E402
from pneu_twin.graph_wiring import graph_for_params  # noqa: E402
from pneu_twin.launcher import Launcher  # noqa: E402
from pneu_twin.setpoint_client import LatchedSetpoint  # noqa: E402
from pneu_twin.model.params import load_params  # noqa: E402
from pneu_twin.plant_node import DEFAULT_COMMAND_TIMEOUT_S  # noqa: E402

pytestmark = pytest.mark.ros

PERIOD_NS = 1_000_000
TIMEOUT_S = DEFAULT_COMMAND_TIMEOUT_S   # 0.1 s tripped with healthy controllers under load


def test_realtime_period_and_command_timeout():
    params = load_params('paper')
    specs = graph_for_params(params, 'paper', sim_time=False,
                             plant_parameters={'command_timeout_s': TIMEOUT_S})
    recorder = StateRecorder('realtime_test')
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
            # --- the period, over 2 s of wall time once both controllers answer
            recorder.spin_until(lambda: False, 0.3)
            start = len(arrivals)
            recorder.spin_until(lambda: False, 2.0)
            window = arrivals[start:]
            stamps = np.array([s for s, _ in window], dtype=np.int64)
            times = np.array([t for _, t in window])
            # on the plant's grid; a plant starved of CPU may leave periods unpublished
            # (an overrun), never stamp off-grid or fall behind the wall clock
            steps = np.diff(stamps)
            assert np.all(steps % PERIOD_NS == 0) and steps.min() > 0, 'states on the 1 ms grid'
            period = (times[-1] - times[0]) / ((stamps[-1] - stamps[0]) / PERIOD_NS)
            assert abs(period - 1e-3) < 0.05e-3, f'mean period {period * 1e3:.4f} ms'
            # --- a killed controller: its valve is centred within the timeout
            assert not plant.wait_for_line('valve b: last command', 0)
            t_kill = time.monotonic()
            ctrl_b.signal(signal.SIGKILL)
            assert recorder.spin_until(lambda: plant.wait_for_line('valve b: last command', 0),
                                       5.0), plant.output()
            detected_s = time.monotonic() - t_kill
            assert detected_s < TIMEOUT_S + 0.5, detected_s
            # ... and the plant keeps running
            n_before = len(recorder.recording.arrivals['a'])
            recorder.spin_until(lambda: False, 0.5)
            assert len(recorder.recording.arrivals['a']) - n_before > 300
            assert plant.returncode is None
            line = next(l for l in plant.lines if 'valve b: last command' in l)
            age = float(line.split('last command ')[1].split(' s old')[0])
            assert TIMEOUT_S <= age < TIMEOUT_S + 0.05, line
    finally:
        if setpoint is not None:
            setpoint.close()
        recorder.close()
