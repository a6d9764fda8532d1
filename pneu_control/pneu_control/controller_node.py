"""Controller node: the P law of one valve (``ros2 run pneu_control controller --ros-args -p axis:=a``).

Subscribes ``/pneu/<axis>/setpoint`` (latched) and ``/pneu/<axis>/state``; for every
state it publishes ``/pneu/<axis>/valve`` with the state's stamp echoed in
``state_stamp`` (and as ``header.stamp``: the command applies from that instant), so
the plant can run lock-step.  The law is :class:`pneu_control.logic.PController`,
the one the offline simulation uses.  Topics and QoS: :mod:`pneu_control.contract`;
parameters: :data:`PARAMETERS`.

Before a setpoint has arrived it commands 5 V (spool centred, hold).  With
``wait_for_setpoint:=true`` it instead does not answer states until it has one: a
lock-step plant then waits at step 0, so a scenario starts with its setpoint in
place (what ``pneu launch --sim-time --setpoint M`` uses).

One twin per domain (:mod:`pneu_control.graph_guard`, parameter ``check_graph``): the
controller checks every 0.5 s that it is the only publisher of its valve and that its
state topic has one publisher; it echoes the plant's run id (``header.frame_id`` of
the state) in its command, and stops when states of two plant runs interleave.  On a
rival it logs one line naming the ``ROS_DOMAIN_ID`` and exits 3.
"""
from __future__ import annotations

import struct
import sys
from typing import Any

from rclpy.node import Node

from pneu_control.contract import (GAIN_V_PER_M, STATE_QOS as STATE_QOS_SPEC, axis_setpoint_topic,
                                   state_topic, valve_topic)
from pneu_control.graph_guard import RunTracker, attach_guard
from pneu_control.logic import GAIN_RANGE, VALVE_CENTRE_V, PController, p_law_voltage
from pneu_control.node_parameters import declare
from pneu_control.parameters import ParamSpec, Range
from pneu_control.qos import SETPOINT_QOS, VALVE_QOS, overridable, profile
from pneu_control.raw_publish import raw_publish
from pneu_control.runtime import run_node
from pneu_control.wire import (CDR_LE, NS_PER_S, WireError, command_struct, frame_bytes,
                               pack_command, state_struct, unpack_state)
from pneu_interfaces.msg import CylinderState, Setpoint, ValveCommand

PARAMETERS = (
    ParamSpec('axis', str, 'a', "which cylinder this controller drives: 'a' (coarse) or "
              "'b' (fine)", choices=('a', 'b'), constraints="'a' or 'b'"),
    ParamSpec('gain_v_per_m', float, GAIN_V_PER_M, 'proportional gain [V/m]: voltage = '
              'clip(5 + gain * (setpoint - position), 0, 10)', range=GAIN_RANGE,
              read_only=False),
    ParamSpec('wait_for_setpoint', bool, False, 'do not answer states before a setpoint has '
              'arrived (lock-step scenarios); false: command 5 V (hold) until then'),
    ParamSpec('state_history_depth', int, STATE_QOS_SPEC.depth, 'keep-last depth of the state '
              'reader: lock-step answers every state (the default); a real-time graph sets 1, '
              'so a controller behind the plant answers the newest state, not a backlog',
              range=Range(1, 1_000_000)),
)


class ControllerNode(Node):
    """P controller of one valve; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        """:param kwargs: passed to ``rclpy.node.Node`` (a composed graph gives ``context``,
            ``cli_args`` with the node's name and parameters)."""
        super().__init__('pneu_controller', **kwargs)
        values = declare(self, PARAMETERS, on_change=self._on_change)
        self.axis = values['axis']
        self._controller = PController(values['gain_v_per_m'])
        self._wait = values['wait_for_setpoint']
        self._setpoint_m: float | None = None
        self._waiting_logged = False
        self._frame = ('', frame_bytes(''))     # the last run id answered, as CDR bytes
        # the short path of _on_state for the run answered last: (unpack, frame bytes,
        # their length, pack), or None until an answer of the general path sets it
        self._fast: tuple | None = None
        # QoS overrides (`-p qos_overrides./pneu/a/state.subscription.reliability:=best_effort`)
        # let the controller meet a real rig whose transducers publish best effort
        self._valve_pub = self.create_publisher(ValveCommand, valve_topic(self.axis), VALVE_QOS,
                                                qos_overriding_options=overridable())
        self._publish = raw_publish(self._valve_pub)
        self.create_subscription(Setpoint, axis_setpoint_topic(self.axis), self._on_setpoint,
                                 SETPOINT_QOS)
        # states in and commands out as CDR bytes (pneu_control.wire: no message objects
        # on the lock-step hot path)
        state_qos = profile(STATE_QOS_SPEC, depth=int(values['state_history_depth']))
        self._state_sub = self.create_subscription(
            CylinderState, state_topic(self.axis), self._on_state, state_qos,
            qos_overriding_options=overridable(), raw=True)
        self._runs = RunTracker()
        self.guard = attach_guard(self, f'controller {self.axis}',
                                  (valve_topic(self.axis), state_topic(self.axis)))
        self.get_logger().info(
            f'axis {self.axis}: gain {self._controller.gain_v_per_m} V/m; '
            + ('waiting for a setpoint before answering' if self._wait
               else 'holding 5 V until a setpoint arrives'))

    def _on_change(self, name: str, value) -> None:
        """An accepted change after start-up (only the gain is writable)."""
        if name == 'gain_v_per_m':
            self._controller = PController(float(value))
            self.get_logger().info(f'gain_v_per_m = {value} V/m')

    def _on_setpoint(self, msg: Setpoint) -> None:
        self._setpoint_m = float(msg.position)
        self.get_logger().info(f'setpoint {self.axis} = {msg.position:.6g} m')

    def _other_run(self, run_id: str) -> bool:
        """True when this state must not be answered: it betrays a second plant."""
        if self.guard is None:
            return False
        if self.guard.conflict is not None:
            return True
        changed, conflict = self._runs.observe(run_id)
        if conflict is None and changed and self.count_publishers(state_topic(self.axis)) > 1:
            conflict = f'{state_topic(self.axis)} carries a second plant run ({run_id})'
        if conflict is not None:
            self.guard.report(self.guard.run_conflict(conflict, state_topic(self.axis)))
            return True
        if changed:
            self.get_logger().info(f'answering plant run {run_id}')
        return False

    def _on_state(self, data: bytes) -> None:
        """Answer one state: the lock-step hot path, once per step per controller.

        The usual case (a little-endian state of the run answered last, a setpoint in
        place, no rival) is one unpack and one pack of compiled layouts
        (:func:`pneu_control.wire.state_struct`) around the P law, set up by the last
        answer of :meth:`_answer`; anything else, and the first state of a run, takes
        :meth:`_answer`, the general path with every check (the same bytes out)."""
        fast = self._fast
        if fast is not None:
            unpack, frame, n, pack = fast
            try:
                head, sec, nanosec, strlen, raw, position, _v, _p1, _p2 = unpack(data)
            except struct.error:
                pass        # too short for this layout: the general path says why
            else:
                guard = self.guard
                setpoint_m = self._setpoint_m
                if raw == frame and strlen == n and head == CDR_LE and nanosec < NS_PER_S \
                        and setpoint_m is not None and (guard is None or guard.conflict is None):
                    # PController.voltage's law, called as it calls it (same float arguments)
                    voltage = p_law_voltage(self._controller.gain_v_per_m, setpoint_m, position)
                    # header.stamp and state_stamp: the state's (sec, nanosec as they came:
                    # nanosec < 1 s, so the stamp's own normalized form)
                    self._publish(pack(head, sec, nanosec, n, frame, voltage, sec, nanosec))
                    return
        self._answer(data)

    def _answer(self, data: bytes) -> None:
        """Answer one state, every check on the way (the run check's usual case, the run
        already answered, is one comparison before :meth:`_other_run`); an answer sets
        up :meth:`_on_state`'s short path for the next states of the same run."""
        self._fast = None
        try:
            msg = unpack_state(data)
        except WireError as error:
            self.get_logger().error(f'ignored state: {error}', throttle_duration_sec=1.0)
            return
        run_id = msg.frame_id
        guard = self.guard
        if guard is not None and (guard.conflict is not None or run_id != self._runs.current) \
                and self._other_run(run_id):
            return
        if self._setpoint_m is None:
            if self._wait:
                if not self._waiting_logged:
                    self.get_logger().info('state received; waiting for a setpoint')
                    self._waiting_logged = True
                return
            voltage = VALVE_CENTRE_V
        else:
            # PController.voltage's law, called as it calls it (same float arguments)
            voltage = p_law_voltage(self._controller.gain_v_per_m, self._setpoint_m,
                                    msg.position)
        if self._frame[0] != run_id:
            self._frame = (run_id, frame_bytes(run_id))
        frame = self._frame[1]
        # header.stamp and state_stamp: the state's; frame id: the run answered
        self._publish(pack_command(msg.stamp_ns, frame, voltage, msg.stamp_ns))
        if guard is None or (guard.conflict is None and run_id == self._runs.current):
            self._fast = (state_struct(frame).unpack_from, frame, len(frame),
                          command_struct(frame).pack)

def main(args=None) -> int:
    return run_node('controller', ControllerNode, args)


if __name__ == '__main__':
    sys.exit(main())
