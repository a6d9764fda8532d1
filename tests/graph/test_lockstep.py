"""Lock-step sim time over real DDS: the node graph reproduces the offline closed loop.

The plant, both controllers and the splitter run as separate processes (started by
``pneu_twin.launcher``); this process publishes the 0 -> 100 mm setpoint (latched)
and records both state topics.  The same physics and control code runs in
:func:`pneu_twin.model.closed_loop.simulate`, so the trajectories must agree sample by
sample, and two graph runs must agree exactly.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip('rclpy')

from tests.helpers.graph import STATE_COLUMNS, run_lockstep  # noqa: E402
from pneu_twin.model.closed_loop import StepScenario, simulate  # noqa: E402
from pneu_twin.model.params import load_params  # noqa: E402
from pneu_twin.run import AxisSeries  # noqa: E402

pytestmark = pytest.mark.ros

DURATION_S = 2.5   # A settles in it (1.99 s of a 2.5 s run with the paper preset)
N_STEPS = int(round(DURATION_S / 1e-3))


@pytest.fixture(scope='module')
def runs():
    first = run_lockstep(DURATION_S)
    second = run_lockstep(DURATION_S)
    return first, second


@pytest.fixture(scope='module')
def reference():
    return simulate(load_params('paper'),
                    StepScenario(setpoint_m=0.1, duration_s=DURATION_S, t_step_s=0.0))


def test_plant_ends_the_scenario_cleanly(runs):
    for run in runs:
        assert run.plant_rc == 0, run.logs['plant']
        assert f'{N_STEPS} steps to t = {DURATION_S:.6f} s' in run.logs['plant']
        assert 'stale commands 0' in run.logs['plant']


def test_graph_reproduces_offline_simulation(runs, reference):
    for run in runs:
        for axis, columns in STATE_COLUMNS.items():
            got = run.recording.array(axis, N_STEPS)
            want = reference.states[:, list(columns)]
            # positions within 1e-12 m (in practice identical), the rest relative
            np.testing.assert_allclose(got[:, 0], want[:, 0], rtol=0, atol=1e-12)
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_settling_time_matches_within_one_period(runs, reference):
    """Step figures of the graph's run (via pneu_twin.analysis) equal the simulation's."""
    analysis = pytest.importorskip('pneu_twin.analysis')
    want = analysis.analyse_run(reference.run()).steps[0]
    assert want.a.settled, 'cylinder A settles inside the run (1.99 s for the paper preset)'
    for run in runs:
        graph_run = dataclasses.replace(
            reference.run(), source='graph',
            a=AxisSeries(reference.t_s, *run.recording.array('a', N_STEPS).T),
            b=AxisSeries(reference.t_s, *run.recording.array('b', N_STEPS).T))
        got = analysis.analyse_run(graph_run).steps[0]
        for name in ('a', 'b', 'total'):
            g, w = getattr(got, name), getattr(want, name)
            assert g.settled == w.settled, name
            if w.settled:
                assert abs(g.settling_time_s - w.settling_time_s) <= 1e-3 + 1e-12, name


def test_two_runs_agree_exactly(runs):
    first, second = runs
    for axis in ('a', 'b'):
        assert np.array_equal(first.recording.array(axis, N_STEPS),
                              second.recording.array(axis, N_STEPS))


def test_pneu_launch_runs_a_scenario_and_stops_everything():
    """`pneu launch --sim-time --setpoint --duration`: prefixed logs, clean stop, exit 0."""
    import os
    import subprocess
    import sys
    proc = subprocess.run(
        [sys.executable, '-m', 'pneu_twin.cli', 'launch', '--sim-time', '--setpoint', '0.1',
         '--duration', '0.2'], capture_output=True, text=True, timeout=120, env=os.environ.copy())
    out = proc.stdout
    assert proc.returncode == 0, out + proc.stderr
    for prefix in ('[plant]', '[controller_a]', '[controller_b]', '[splitter]'):
        assert prefix in out
    assert '200 steps to t = 0.200000 s' in out
    assert '[launch] scenario done' in out
    assert 'did not stop' not in out
