"""Splitter node: the total setpoint X into the two cylinder setpoints (``ros2 run pneu_control splitter``).

Subscribes ``/pneu/setpoint`` (latched publishers and any other QoS: see
:mod:`pneu_control.contract`); for a valid X publishes ``/pneu/a/setpoint`` =
ratio_a * X and ``/pneu/b/setpoint`` = (1 - ratio_a) * X, latched (transient_local,
depth 1) so a controller that starts later gets the current setpoints.  The split
and its checks are :class:`pneu_control.logic.SetpointSplitter`, the ones the
offline simulation uses.  A setpoint that is not finite, negative or beyond reach
(min(stroke_a / ratio_a, stroke_b / (1 - ratio_a))) is refused with a log naming
the range; the previous setpoints stay.

Parameters (:data:`PARAMETERS`) ``ratio_a``, ``stroke_a_m``, ``stroke_b_m`` default to
the twin's (:mod:`pneu_control.contract`: 0.9, 0.3 m, 0.2 m, the 'paper' preset's).
They are parameters rather than a preset name because ``pneu_control`` does not
depend on ``pneu_twin`` (where the presets live); ``pneu launch`` passes the values
of the preset it runs.  The outgoing header stamp is the
incoming one (the publisher's time of issue), or this node's clock when it is zero:
echoing the stamp is the splitter's acknowledgement, which ``pneu setpoint`` waits for.
"""
from __future__ import annotations

import sys
from typing import Any

from rclpy.node import Node

from pneu_control.contract import (AXES, SETPOINT_TOPIC, SPLIT_RATIO_A, STROKE_A_M, STROKE_B_M,
                                   axis_setpoint_topic)
from pneu_control.graph_guard import attach_guard
from pneu_control.logic import SPLIT_RATIO_RANGE, STROKE_RANGE, SetpointSplitter
from pneu_control.node_parameters import declare
from pneu_control.parameters import ParamSpec
from pneu_control.qos import SETPOINT_INPUT_QOS, SETPOINT_QOS
from pneu_control.runtime import run_node
from pneu_control.sample_copies import SampleCopies
from pneu_interfaces.msg import Setpoint

PARAMETERS = (
    ParamSpec('ratio_a', float, SPLIT_RATIO_A, 'share of a move given to cylinder A',
              range=SPLIT_RATIO_RANGE),
    ParamSpec('stroke_a_m', float, STROKE_A_M, 'stroke of cylinder A [m] (bounds its setpoint)',
              range=STROKE_RANGE),
    ParamSpec('stroke_b_m', float, STROKE_B_M, 'stroke of cylinder B [m] (bounds its setpoint)',
              range=STROKE_RANGE),
)


class SplitterNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        """:param kwargs: passed to ``rclpy.node.Node`` (a composed graph gives ``context``,
            ``cli_args`` with the node's name and parameters)."""
        super().__init__('pneu_splitter', **kwargs)
        values = declare(self, PARAMETERS)
        self._splitter = SetpointSplitter(values['ratio_a'], values['stroke_a_m'],
                                          values['stroke_b_m'])
        self._current: float | None = None
        self._copies = SampleCopies()
        self._pubs = {axis: self.create_publisher(Setpoint, axis_setpoint_topic(axis),
                                                  SETPOINT_QOS) for axis in AXES}
        # latched publishers (pneu setpoint) and any other (ROS defaults, best effort)
        for route, qos in enumerate(SETPOINT_INPUT_QOS):
            self.create_subscription(Setpoint, SETPOINT_TOPIC,
                                     lambda msg, r=route: self._on_setpoint(msg, r), qos)
        # one twin per domain: a second splitter is a rival (pneu_control.graph_guard)
        self.guard = attach_guard(self, 'splitter', [axis_setpoint_topic(a) for a in AXES])
        self.get_logger().info(
            f'ratio_a {self._splitter.ratio_a}, reach [0, {self._splitter.max_setpoint_m:.6g}] m')

    def _on_setpoint(self, msg: Setpoint, route: int) -> None:
        # a latched reliable publisher reaches several subscriptions: take its sample once
        key = (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id,
               msg.position.hex())   # hex: a NaN equals itself, so its copies are dropped too
        if self._copies.is_copy(key, route):
            return
        try:
            x_a, x_b = self._splitter.split(msg.position)
        except ValueError as error:
            keep = 'none yet' if self._current is None else f'{self._current:.6g} m'
            self.get_logger().error(f'refused: {error} (m); the setpoint stays ({keep})')
            return
        self._current = msg.position
        stamp = msg.header.stamp
        if stamp.sec == 0 and stamp.nanosec == 0:
            stamp = self.get_clock().now().to_msg()
        for axis, value in zip(AXES, (x_a, x_b)):
            out = Setpoint()
            out.header.stamp = stamp
            out.header.frame_id = msg.header.frame_id
            out.position = value
            self._pubs[axis].publish(out)
        self.get_logger().info(f'setpoint {msg.position:.6g} m -> a {x_a:.6g} m, b {x_b:.6g} m')


def main(args=None) -> int:
    return run_node('splitter', SplitterNode, args)


if __name__ == '__main__':
    sys.exit(main())
