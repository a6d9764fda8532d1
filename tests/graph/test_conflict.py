"""One twin per ROS domain: two graphs on one domain are detected, never reported as a success.

Two lock-step `pneu launch --sim-time --setpoint 0.1 / 0.05 --duration 3 --record` at
once on the session's domain (ROS_DOMAIN_ID set, so neither claims a free one):
at least one reports the conflict in a line naming the domain with a non-zero
status, and a launch that exits 0 holds only its own data: one plant run (the run id
in ``header.frame_id`` of every state), its own setpoint, one state per period.
A graph started beside a running one is refused before it starts anything.
"""
from __future__ import annotations

import os

import pytest

pytest.importorskip('rclpy')

from pneu_control.contract import SETPOINT_TOPIC, STATE_A_TOPIC  # noqa: E402
from pneu_control.graph_guard import NOT_YET_NAMED  # noqa: E402
from tests.helpers.processes import Pneu  # noqa: E402

pytestmark = pytest.mark.ros

DURATION_S = 3.0


def bag_contents(bag) -> dict:
    """Run ids, setpoints and state stamps in a bag, decoded by the independent mcap_ros2."""
    from mcap_ros2.reader import read_ros2_messages
    runs, setpoints, stamps = set(), [], []
    for m in read_ros2_messages(str(bag), topics=[STATE_A_TOPIC, SETPOINT_TOPIC]):
        if m.channel.topic == SETPOINT_TOPIC:
            setpoints.append(m.ros_msg.position)
        else:
            runs.add(m.ros_msg.header.frame_id)
            stamps.append(m.ros_msg.header.stamp.sec * 10**9 + m.ros_msg.header.stamp.nanosec)
    return {'runs': runs, 'setpoints': setpoints, 'stamps': stamps}


def test_two_graphs_on_one_domain_report_the_conflict(tmp_path):
    domain = os.environ['ROS_DOMAIN_ID']
    launches = {}
    for setpoint in ('0.1', '0.05'):
        bag = tmp_path / f'step-{setpoint}.mcap'
        launches[setpoint] = (bag, Pneu('launch', '--sim-time', '--setpoint', setpoint,
                                        '--duration', str(DURATION_S), '--record', str(bag)))
    status = {sp: launch.finish(300.0) for sp, (_, launch) in launches.items()}
    logs = {sp: launch.output() for sp, (_, launch) in launches.items()}
    assert any(rc != 0 for rc in status.values()), logs
    for setpoint, (bag, launch) in launches.items():
        if status[setpoint] != 0:
            errors = [line for line in launch.lines if line.startswith('[launch] error:')]
            assert len(errors) == 1 and f'ROS_DOMAIN_ID {domain}' in errors[0], logs[setpoint]
            assert 'Traceback' not in logs[setpoint], logs[setpoint]
            continue
        # a success must be a clean run: our plant only, our setpoint only
        got = bag_contents(bag)
        assert len(got['runs']) == 1, (got['runs'], logs[setpoint][-3000:])
        assert got['setpoints'] == [float(setpoint)], got['setpoints']
        assert sorted(set(got['stamps'])) == [k * 10**6 for k in range(int(DURATION_S * 1e3) + 1)]


def test_a_graph_beside_a_running_one_is_refused_and_the_first_goes_on(tmp_path):
    domain = os.environ['ROS_DOMAIN_ID']
    first = Pneu('launch')
    try:
        assert first.wait_for(lambda: first.saw('valve a: commands arriving')
                              and first.saw('valve b: commands arriving'), 90.0), first.output()
        second = Pneu('launch', '--sim-time', '--setpoint', '0.05', '--duration', '1')
        assert second.finish(60.0) == 1, second.output()
        refusal = [line for line in second.lines if line.startswith('[launch] error:')]
        assert len(refusal) == 1 and f'ROS_DOMAIN_ID {domain} already has a twin' in refusal[0], \
            second.output()
        assert not any(line.startswith(('[plant]', '[splitter]')) for line in second.lines)
        assert first.proc.poll() is None, first.output()[-3000:]
        assert not first.saw('graph conflict'), first.output()[-3000:]
    finally:
        first.proc.terminate()
        assert first.finish(60.0) == 130, first.output()[-3000:]


def test_a_second_plant_started_by_hand_stops_both_plants():
    """Past the launcher's check (a plant started alone): the graph guards catch it."""
    import subprocess
    import sys
    first = Pneu('launch')
    try:
        assert first.wait_for(lambda: first.saw('valve a: commands arriving'), 90.0), \
            first.output()
        rogue = subprocess.run([sys.executable, '-m', 'pneu_twin.plant_node', '--ros-args',
                                '-r', '__node:=rogue_plant'], capture_output=True, text=True,
                               timeout=120, env=os.environ.copy())
        assert rogue.returncode == 3, rogue.stdout + rogue.stderr
        conflict = [l for l in (rogue.stdout + rogue.stderr).splitlines() if 'graph conflict' in l]
        assert conflict and f'ROS_DOMAIN_ID {os.environ["ROS_DOMAIN_ID"]}' in conflict[0]
        # names the other node: the first graph's plant, or its controller answering it,
        # or says that discovery has not named it yet (its endpoint came first: seen once
        # in a clean-clone CI run, as rmw's _NODE_NAME_UNKNOWN_ before this wording)
        assert any(name in conflict[0] for name in ('/plant', '/controller_', NOT_YET_NAMED)), \
            conflict[0]
        assert '_UNKNOWN_' not in conflict[0], conflict[0]
        assert first.finish(60.0) == 1, first.output()[-3000:]
        errors = [line for line in first.lines if line.startswith('[launch] error:')]
        assert len(errors) == 1 and 'another twin graph shares ROS_DOMAIN_ID' in errors[0], \
            first.output()[-3000:]
    finally:
        if first.proc.poll() is None:
            first.proc.terminate()
            first.finish(60.0)


def test_a_scenario_run_claims_a_free_domain_unless_one_is_set():
    """Without ROS_DOMAIN_ID a scenario claims a free one: never the one this session holds."""
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    run = Pneu('launch', '--sim-time', '--setpoint', '0.1', '--duration', '0.1', env=env)
    assert run.finish(120.0) == 0, run.output()[-3000:]
    line = next(l for l in run.lines if l.startswith('[launch] ROS_DOMAIN_ID'))
    claimed = int(line.split()[2])
    assert line.endswith('(claimed: free)') and claimed != int(os.environ['ROS_DOMAIN_ID']), line
