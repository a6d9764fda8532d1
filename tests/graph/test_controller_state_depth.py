"""The controllers' state readers: every state in lock-step, only the newest in real time.

A real-time graph (``graph_wiring.graph(sim_time=False)``) gives each controller
``state_history_depth`` = 1, so a controller behind the plant answers the newest state
instead of a backlog; a lock-step graph leaves the default, the contract's depth
(10,000: the plant waits for the answer to every state).  The depth the controller's
subscription really has is read back from the rclpy subscription of a real
ControllerNode built from the wiring's own ``--ros-args``; a depth outside its range is
refused at start-up with the parameter named.
"""
from __future__ import annotations

import pytest

pytest.importorskip('rclpy')

import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402

from pneu_control.contract import STATE_QOS  # noqa: E402
from pneu_twin.graph_wiring import REALTIME_CONTROLLER_STATE_DEPTH, graph  # noqa: E402

pytestmark = pytest.mark.ros


def _specs(sim_time: bool):
    return {spec.name: spec for spec in graph('paper', 0.9, 0.3, 0.2, 10.0, sim_time=sim_time)}


def test_real_time_wiring_gives_the_controllers_depth_1_and_lock_step_the_default():
    realtime, lockstep = _specs(False), _specs(True)
    for axis in 'ab':
        assert realtime[f'controller_{axis}'].parameters['state_history_depth'] == 1
        assert 'state_history_depth' not in lockstep[f'controller_{axis}'].parameters
    assert REALTIME_CONTROLLER_STATE_DEPTH == 1


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx, args=[])
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _controller(context, sim_time: bool):
    from pneu_control.controller_node import ControllerNode
    spec = _specs(sim_time)['controller_a']
    args = spec.ros_args() + ['-p', 'check_graph:=false']
    return ControllerNode(context=context, cli_args=args)


@pytest.mark.parametrize('sim_time, depth', [(False, 1), (True, STATE_QOS.depth)])
def test_the_controller_subscribes_with_the_wired_depth(context, sim_time, depth):
    node = _controller(context, sim_time)
    try:
        assert node._state_sub.qos_profile.depth == depth
        assert STATE_QOS.depth == 10_000     # lock-step keeps every state
    finally:
        node.destroy_node()


def test_a_depth_of_0_is_refused_naming_the_parameter(context):
    from pneu_control.controller_node import ControllerNode
    from rclpy.exceptions import InvalidParameterValueException
    # rclpy refuses it against the descriptor's range (a node process then exits with
    # the line, as for every parameter: tests/graph/test_bad_input.py)
    with pytest.raises(InvalidParameterValueException, match='state_history_depth.*Min: 1'):
        ControllerNode(context=context, cli_args=['--ros-args', '-p', 'state_history_depth:=0',
                                                  '-p', 'check_graph:=false'])
