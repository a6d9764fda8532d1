"""The controllers meet a real rig: transducers that publish best effort.

A rig's drivers rarely offer the twin's reliable profile; a reliable subscription
never matches a best-effort publisher.  ROS's QoS overrides (read-only parameters
``qos_overrides.<topic>.subscription.*``) let a user say so at start-up.  Here a
test node stands in for the rig's transducer of axis A, publishing best effort,
and a real controller process started with the override answers it.
"""
from __future__ import annotations

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.qos import qos_profile_sensor_data  # noqa: E402

from pneu_control.contract import SETPOINT_A_TOPIC, STATE_A_TOPIC, VALVE_A_TOPIC  # noqa: E402
from pneu_control.qos import SETPOINT_QOS, VALVE_QOS  # noqa: E402
from pneu_interfaces.msg import CylinderState, Setpoint, ValveCommand  # noqa: E402
from pneu_twin.graph_wiring import NodeSpec  # noqa: E402
from pneu_twin.launcher import Launcher  # noqa: E402

from tests.helpers.graph import StateRecorder  # noqa: E402

pytestmark = pytest.mark.ros

GAIN_V_PER_M = 10.0
SETPOINT_M = 0.05
POSITION_M = 0.01


def test_controller_answers_a_best_effort_transducer_with_a_qos_override():
    rig = StateRecorder('rig_transducer_a')
    try:
        node = rig.node
        state_pub = node.create_publisher(CylinderState, STATE_A_TOPIC, qos_profile_sensor_data)
        setpoint_pub = node.create_publisher(Setpoint, SETPOINT_A_TOPIC, SETPOINT_QOS)
        answers: list[float] = []
        node.create_subscription(ValveCommand, VALVE_A_TOPIC,
                                 lambda m: answers.append(m.voltage), VALVE_QOS)
        spec = NodeSpec('controller_a', 'pneu_control.controller_node', {
            'axis': 'a', 'gain_v_per_m': GAIN_V_PER_M,
            'qos_overrides./pneu/a/state.subscription.reliability': 'best_effort'})
        with Launcher(out=None) as launcher:
            launcher.start([spec])
            msg = Setpoint()
            msg.position = SETPOINT_M
            setpoint_pub.publish(msg)
            state = CylinderState()
            state.position = POSITION_M

            def publish_state() -> None:
                state.header.stamp = node.get_clock().now().to_msg()
                state_pub.publish(state)
            expected = 5.0 + GAIN_V_PER_M * (SETPOINT_M - POSITION_M)   # the P law [V]
            assert rig.spin_until(lambda: any(abs(v - expected) < 1e-9 for v in answers), 60.0,
                                  publish_state), (answers[-5:], launcher['controller_a'].output())
    finally:
        rig.close()
