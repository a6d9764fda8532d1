"""The default command timeout does not trip with healthy controllers under load.

A real-time graph (plant, two controllers, splitter; separate processes) runs with two
busy CPU loops beside it on the 2-core machine for a few seconds after both
controllers answer, at the plant's default ``command_timeout_s``.  The plant's summary
must count no valve centred by the timeout and no stale command (one answering a state
older than the timeout when the plant takes it), and its longest command gap must be
below the timeout (the figure the default was chosen from, benchmarks/bench_graph.py),
and so must the oldest a held command got (by the state it answers) before the next.
"""
from __future__ import annotations

import re
import time

import pytest

pytest.importorskip('rclpy')

from tests.helpers.processes import busy_loops  # noqa: E402
from pneu_twin.graph_wiring import graph_for_params  # noqa: E402
from pneu_twin.launcher import Launcher  # noqa: E402
from pneu_twin.setpoint_client import LatchedSetpoint  # noqa: E402
from pneu_twin.model.params import load_params  # noqa: E402
from pneu_twin.plant_node import DEFAULT_COMMAND_TIMEOUT_S  # noqa: E402

pytestmark = pytest.mark.ros

LOADED_S = 6.0


def test_no_timeout_with_two_busy_loops_at_the_default():
    specs = graph_for_params(load_params('paper'), 'paper', sim_time=False)
    setpoint = None
    with Launcher(out=None) as launcher:
        launcher.start(specs)
        plant = launcher['plant']
        try:
            setpoint = LatchedSetpoint(0.1, node_name='timeout_test_setpoint')
            assert plant.wait_for_line('valve a: commands arriving', 90.0), plant.output()
            assert plant.wait_for_line('valve b: commands arriving', 30.0), plant.output()
            with busy_loops(2):
                t_end = time.monotonic() + LOADED_S
                while time.monotonic() < t_end:
                    assert not launcher.died(), plant.output()[-3000:]
                    time.sleep(0.1)
        finally:
            if setpoint is not None:
                setpoint.close()
        launcher.stop()
    out = plant.output()
    summary = next(line for line in plant.lines if 'realtime summary' in line)
    print(summary)
    assert f'command_timeout_s {DEFAULT_COMMAND_TIMEOUT_S:g} s: a 0 b 0' in summary, summary
    assert 'last command' not in out, out[-3000:]
    assert 'stale commands a 0 b 0,' in summary, summary
    gaps = [float(g) for g in re.search(r'longest command gap a ([\d.]+) ms b ([\d.]+) ms',
                                        summary).groups()]
    assert 0 < max(gaps) < DEFAULT_COMMAND_TIMEOUT_S * 1e3, summary
    # what the timeout sees: a held command's age by the state it answers
    oldest = [float(g) for g in re.search(r'oldest held command a ([\d.]+) ms b ([\d.]+) ms',
                                          summary).groups()]
    assert 0 < max(oldest) < DEFAULT_COMMAND_TIMEOUT_S * 1e3, summary
