"""`pneu simulate` and `pneu demo` through the real command line."""
from __future__ import annotations

import json

import pytest

from pneu_control.contract import STATE_A_TOPIC
from pneu_twin.model.closed_loop import StepScenario, simulate
from pneu_twin.model.params import load_params
from tests.helpers.processes import run_pneu as pneu

KEYS = {'settling_time_s', 'rise_time_s', 'overshoot_pct', 'peak_m', 'final_m',
        'steady_state_error_m'}


def test_simulate_json_has_the_shared_layout_and_the_core_numbers():
    done = pneu('simulate', '--json', '--duration', '2', '--setpoint', '0.08')
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert len(data['steps']) == 1
    step = data['steps'][0]
    assert step['t_step_s'] == 0.0 and step['setpoint_m'] == pytest.approx(0.08)
    for part in ('total', 'a', 'b'):
        assert set(step[part]) >= KEYS
    core = simulate(load_params('paper'), StepScenario(setpoint_m=0.08, duration_s=2.0))
    assert step['total']['final_m'] == pytest.approx(core.total_m[-1], abs=1e-12)
    assert step['a']['final_m'] == pytest.approx(core.states[-1, 0], abs=1e-12)


@pytest.mark.parametrize('args, fragment', [
    (['--setpoint', 'nan'], 'setpoint position = nan is outside the allowed range [0.0, 0.333'),
    (['--setpoint', '-0.01'], 'setpoint position = -0.01'),
    (['--setpoint', '0.4'], 'setpoint position = 0.4'),
    (['--duration', '0'], 'duration = 0.0 s is outside the allowed range (0, 3600] s'),
    (['--band', '1.5'], '--band = 1.5 is outside the allowed range (0, 1)'),
    (['--params', 'nope'], "preset 'nope' does not exist"),
])
def test_simulate_refuses_bad_input_in_one_line(args, fragment):
    done = pneu('simulate', *args)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('pneu simulate: error: ')
    assert fragment in lines[0]


def test_demo_runs_the_graph_records_and_analyses(tmp_path):
    done = pneu('demo', '--out', str(tmp_path))
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert 'largest position difference 0 mm over 5001 samples' in done.stdout
    png = tmp_path / 'demo-step.png'
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    # the bag read back by an independent reader
    from mcap_ros2.reader import read_ros2_messages
    states = [m for m in read_ros2_messages(str(tmp_path / 'demo-step.mcap'),
                                            topics=[STATE_A_TOPIC])]
    # state 0 is republished until both controllers have answered it (lock-step start-up,
    # plant_lockstep.STARTUP_REPUBLISH_S), so under load the bag can hold it more than once:
    # the run's states are the distinct stamps, and only state 0 may repeat
    stamps = [(m.ros_msg.header.stamp.sec, m.ros_msg.header.stamp.nanosec) for m in states]
    assert len(set(stamps)) == 5001
    assert all(s == stamps[0] for s in stamps[:len(stamps) - 5000])
    assert stamps[len(stamps) - 5000:] == sorted(set(stamps))[1:]
    core = simulate(load_params('paper'), StepScenario(setpoint_m=0.1, duration_s=5.0))
    assert states[-1].ros_msg.position == core.states[-1, 0]
    figures = json.loads((tmp_path / 'demo-step.json').read_text())
    assert figures['steps'][0]['total']['final_m'] == pytest.approx(core.total_m[-1], abs=1e-12)
