"""Send a total setpoint to a running graph and know whether the splitter applied it.

What ``pneu setpoint``, ``pneu launch --setpoint`` and the graph tests use.  The
setpoint is published latched (reliable, transient_local, depth 1) on
``/pneu/setpoint`` from a node of its own rclpy context.  Delivery is
acknowledged by the application, not by DDS: the splitter answers a setpoint it
applies by publishing the two cylinder setpoints with the *same header stamp*
(``splitter_node``), so the client waits until it has seen ``/pneu/a/setpoint``
and ``/pneu/b/setpoint`` carrying its stamp and summing to its position.  A DDS
acknowledgement says only that some reader (a recorder, say) has the sample in its
queue; it says nothing about the splitter, which may not even have matched yet.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

# [m] x_a + x_b may differ from X by the rounding of ratio * X and (1 - ratio) * X
SUM_TOLERANCE_M = 1e-12


@dataclass(frozen=True)
class Delivery:
    """What became of a setpoint.

    :param applied: the splitter echoed it on both cylinder setpoints.
    :param splitters: publishers of ``/pneu/a/setpoint`` seen (0: no splitter there).
    :param waited_s: wall time spent waiting [s].
    :param readers_acknowledged: every reader of ``/pneu/setpoint`` discovered (the
        splitter, a recorder) had acknowledged the sample when the client left.
    """

    applied: bool
    splitters: int
    waited_s: float
    readers_acknowledged: bool = False


def domain_id() -> str:
    """The ROS_DOMAIN_ID this process talks on, for messages."""
    return os.environ.get('ROS_DOMAIN_ID', '0')


class LatchedSetpoint:
    """Publishes one total setpoint on ``/pneu/setpoint``, latched, from this process.

    The publisher lives until :meth:`close`, so a splitter that starts later still
    gets the setpoint (transient_local).  Uses its own rclpy context.

    :param position_m: total setpoint X [m], finite.
    :param node_name: name of the client node.
    :param stamp_ns: header stamp [ns] on the run's clock; ``None`` stamps the wall
        time now (unique per call, which is what the splitter's echo is matched by).
        A lock-step run passes 1 ns: the setpoint applies from state 0.
    :param context: an initialised rclpy context to join (a composed graph's);
        None: a context of its own.  With a given context the caller spins
        :attr:`node`, and :meth:`wait_applied` is not available.
    """

    def __init__(self, position_m: float, node_name: str = 'pneu_setpoint',
                 stamp_ns: int | None = None, context=None) -> None:
        if not math.isfinite(position_m):
            raise ValueError(f'setpoint position = {position_m!r} must be finite')
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        from pneu_control.contract import AXES, SETPOINT_TOPIC, axis_setpoint_topic
        from pneu_control.qos import SETPOINT_QOS
        from pneu_control.stamps import set_stamp
        from pneu_interfaces.msg import Setpoint
        # own context (and so own DDS participant) unless one is given: a composed graph
        # passes its own, and spins :attr:`node` in its executor
        self._own_context = context is None
        self._context = Context() if context is None else context
        if self._own_context:
            rclpy.init(context=self._context, args=[])
        self._node = Node(node_name, context=self._context,
                          enable_rosout=False, start_parameter_services=False)
        self._executor = None
        if self._own_context:
            self._executor = SingleThreadedExecutor(context=self._context)
            self._executor.add_node(self._node)
        msg = Setpoint()
        if stamp_ns is None:    # issued now, on this process's (wall) clock
            msg.header.stamp = self._node.get_clock().now().to_msg()
        else:                   # on the run's clock
            set_stamp(msg.header.stamp, stamp_ns)
        msg.position = float(position_m)
        self.position_m = msg.position
        self.stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        self._echo: dict[str, float] = {}
        self._axis_topic_a = axis_setpoint_topic('a')
        # subscribe to the splitter's answer before asking, so no answer can be missed
        for axis in AXES:
            self._node.create_subscription(
                Setpoint, axis_setpoint_topic(axis),
                lambda m, a=axis: self._on_axis_setpoint(a, m), SETPOINT_QOS)
        self._pub = self._node.create_publisher(Setpoint, SETPOINT_TOPIC, SETPOINT_QOS)
        self._pub.publish(msg)

    def _on_axis_setpoint(self, axis: str, msg) -> None:
        if (msg.header.stamp.sec, msg.header.stamp.nanosec) == self.stamp:
            self._echo[axis] = msg.position

    def applied(self) -> bool:
        """True once both cylinder setpoints echo this stamp and sum to the position."""
        if len(self._echo) < 2:
            return False
        return abs(sum(self._echo.values()) - self.position_m) <= SUM_TOLERANCE_M * max(
            1.0, abs(self.position_m))

    def wait_applied(self, timeout_s: float, readers_s: float = 3.0) -> Delivery:
        """Wait until the splitter has applied the setpoint, then give other readers a moment.

        :param timeout_s: how long to wait for the splitter's echo [s].
        :param readers_s: afterwards, how long to wait for every discovered reader of
            ``/pneu/setpoint`` (a recorder) to acknowledge the sample [s]; a reader
            that has not is counted, not waited for: the splitter has the setpoint.
        """
        if self._executor is None:
            raise RuntimeError('wait_applied needs the client\'s own context')
        start = time.monotonic()
        deadline = start + timeout_s
        splitters = 0
        while not self.applied() and time.monotonic() < deadline:
            self._executor.spin_once(timeout_sec=0.02)
            splitters = max(splitters, self._node.count_publishers(self._axis_topic_a))
        if not self.applied():
            return Delivery(False, splitters, time.monotonic() - start)
        splitters = max(splitters, self._node.count_publishers(self._axis_topic_a))
        acknowledged = self._settle_readers(readers_s)
        return Delivery(True, splitters, time.monotonic() - start, acknowledged)

    def _settle_readers(self, budget_s: float, settle_s: float = 1.0) -> bool:
        """Wait (within ``budget_s``) for the reader count to settle and all to acknowledge.

        A splitter and a recorder are discovered at different moments: leaving after
        the first reader would leave a late-discovered recorder without the setpoint.
        One second without a new reader: Fast DDS's repeated initial announcements
        come every 0.1 s, so a loaded machine gets several chances to match.
        """
        from rclpy.duration import Duration
        deadline = time.monotonic() + budget_s
        count, since = self._pub.get_subscription_count(), time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - since < settle_s:
            time.sleep(0.02)
            current = self._pub.get_subscription_count()
            if current != count:
                count, since = current, time.monotonic()
        left = max(0.0, deadline - time.monotonic())
        return bool(self._pub.wait_for_all_acked(Duration(seconds=left)))

    @property
    def node(self):
        """The client's rclpy node (to be spun by the owner of a given context)."""
        return self._node

    def close(self) -> None:
        import rclpy
        if self._executor is not None:
            self._executor.shutdown()
        self._node.destroy_node()
        if self._own_context:
            rclpy.try_shutdown(context=self._context)
