"""Plant node: both cylinders of the twin on the wire (``ros2 run pneu_twin plant``).

Wraps :class:`pneu_twin.model.plant.Plant` (the model core; no physics here).
Publishes ``/pneu/a/state`` and ``/pneu/b/state`` (``CylinderState``, header.stamp =
plant time = steps * period: from 0 in lock-step sim time; in real time from the
node clock's time at the first tick, so states, setpoints and a recorder share the
wall clock as they would on the rig), subscribes ``/pneu/a/valve`` and
``/pneu/b/valve``.  Topics and QoS: :mod:`pneu_control.contract`.

Modes (parameter ``mode``): ``lockstep`` (sim time; the plant owns ``/clock``, which
it publishes every 10 ms of sim time, ``CLOCK_PERIOD_S``, and steps when both valves
answered the current state: :mod:`pneu_twin.plant_lockstep`) and ``realtime`` (a
wall-clock loop with a zero-order hold and a command timeout, default 1 s, chosen from
measured gaps: see :data:`DEFAULT_COMMAND_TIMEOUT_S`; :mod:`pneu_twin.plant_realtime`).
Parameters: :data:`PARAMETERS` (the table is in :mod:`pneu_twin.plant_parameters`).

One twin per domain (:mod:`pneu_control.graph_guard`; parameter ``check_graph``):
the plant checks every 0.5 s that it is the only publisher of the states (and of
``/clock``) and that each valve has one publisher, writes a random run id into
``header.frame_id`` of its states, and refuses a command echoing another run's id.
It publishes nothing until discovery has had 1 s to find a rival.  On a rival it
logs one line naming the ``ROS_DOMAIN_ID`` and the other node and exits 3.

A NaN or out-of-range (outside 0-10 V) command is refused with a log and that
valve's last valid command holds (5 V before any).  With ``duration_s`` > 0 the plant
stops after that much plant time (lock-step: after the state at t = duration), exit 0.
"""
from __future__ import annotations

import struct
import sys
from functools import partial
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg

from pneu_control.contract import (AXES, CLOCK_PERIOD_S, CLOCK_TOPIC,
                                   STATE_QOS as STATE_QOS_SPEC, VALVE_QOS as VALVE_QOS_SPEC,
                                   state_topic, valve_topic)
from pneu_control.graph_guard import GraphGuard, is_run_id, new_run_id
from pneu_control.logic import VALVE_CENTRE_V
from pneu_control.node_parameters import declare
from pneu_control.qos import CLOCK_QOS, VALVE_QOS, overridable, profile
from pneu_control.raw_publish import raw_publish
from pneu_control.runtime import StartupError, run_node
from pneu_control.wire import (CDR_LE, NS_PER_S, Command, WireError, command_struct,
                               frame_bytes, pack_clock, state_struct, unpack_command)
from pneu_interfaces.msg import CylinderState, ValveCommand
from pneu_twin.model.layout import P1, P2, STATE_AXIS, V, X
from pneu_twin.model.plant import CommandError, Plant, check_voltage
from pneu_twin.plant_lockstep import LockstepScheduler
# the parameter table (re-exported: tests and benchmarks import the timeout from here)
from pneu_twin.plant_parameters import (DEFAULT_COMMAND_TIMEOUT_S, MODES, PARAMETERS,  # noqa: F401
                                        REALTIME_VALVE_DEPTH, plant_params)
from pneu_twin.plant_realtime import RealtimeScheduler
from pneu_twin.plant_run_end import RunEndRecord, wait_acked

# How long the plant waits for its last states to be acknowledged [s].  A run that ended
# by its duration waits long: a recorder's reader that dropped samples under load gets
# them again only at the writer's next heartbeat (every 3 s by Fast DDS's default), and a
# 2 s wait lost the last 2 s of a lock-step demo bag once (A 1,961 states, B none).
# After a stop signal the user is waiting, and the stop watchdog's 4 s run.
FLUSH_DONE_S = 30.0
FLUSH_STOPPED_S = 1.5


class PlantNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        """:param kwargs: passed to ``rclpy.node.Node`` (a composed graph gives ``context``,
            ``cli_args`` with the node's name and parameters)."""
        super().__init__('pneu_plant', **kwargs)
        values = declare(self, PARAMETERS, on_change=self._on_change)
        self.mode = values['mode']
        self.period_s = float(values['period_s'])
        self.period_ns = int(round(self.period_s * 1e9))
        self._stamp_origin_ns = 0     # real time moves it to the clock's time at start
        if abs(self.period_ns * 1e-9 - self.period_s) > 1e-15:
            raise StartupError(f'period_s = {self.period_s!r} s is not a whole number of ns')
        self.command_timeout_s = float(values['command_timeout_s'])
        duration_s = float(values['duration_s'])
        self.final_step = int(round(duration_s / self.period_s)) if duration_s > 0 else None
        self.params = plant_params(values)
        self.plant = Plant(self.params, self.period_s)
        # load the compiled kernel now (a scratch plant), not in the first period
        Plant(self.params, self.period_s).step(VALVE_CENTRE_V, VALVE_CENTRE_V)

        self.done = Future()
        self.finished = False     # done, as a plain flag for the per-command test
        self.conflict: str | None = None
        # the identity of this run, in header.frame_id of every state; controllers echo
        # it, so a command answering another plant is recognised (graph_guard)
        self.run_id = new_run_id()
        # states out, commands in as CDR bytes (pneu_control.wire: no message objects)
        self._frame = frame_bytes(self.run_id)
        self._frame_len = len(self._frame)
        self._pack_state = state_struct(self._frame).pack
        self._unpack_command = command_struct(self._frame).unpack_from
        # /clock every CLOCK_PERIOD_S of sim time (pneu_control.contract), at least every step
        self._clock_every = max(1, int(round(CLOCK_PERIOD_S / self.period_s)))
        state_qos = profile(STATE_QOS_SPEC, depth=int(values['state_history_depth']))
        # QoS overrides (`-p qos_overrides./pneu/a/valve.subscription.reliability:=...`) so
        # the plant can stand in for a rig whose drivers use other profiles
        self._state_pubs = {axis: self.create_publisher(CylinderState, state_topic(axis), state_qos,
                                                        qos_overriding_options=overridable())
                            for axis in AXES}
        self._publish_a, self._publish_b = (raw_publish(self._state_pubs[a]) for a in AXES)
        self._clock_pub = (self.create_publisher(ClockMsg, CLOCK_TOPIC, CLOCK_QOS)
                           if self.mode == 'lockstep' else None)
        self._publish_clock = None if self._clock_pub is None else raw_publish(self._clock_pub)
        # real time holds only the newest command of each valve, so its reader keeps the
        # last REALTIME_VALVE_DEPTH: a plant behind its commands on a loaded machine skips
        # the older ones instead of working through seconds of them while its timer waits
        # behind them in the EventsExecutor's queue (issue 12: 8.5 s without a tick).
        # Lock-step needs every answer.
        valve_qos = (VALVE_QOS if self.mode == 'lockstep'
                     else profile(VALVE_QOS_SPEC, depth=REALTIME_VALVE_DEPTH))
        self._valve_subs = {
            axis: self.create_subscription(ValveCommand, valve_topic(axis),
                                           partial(self._on_valve, axis), valve_qos,
                                           qos_overriding_options=overridable(), raw=True)
            for axis in AXES}
        # latest valid command per axis (5 V before any)
        self.held = {axis: VALVE_CENTRE_V for axis in AXES}
        self.steady_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self.refused_commands = 0
        self.guard = None
        if values['check_graph']:
            topics = [state_topic(a) for a in AXES] + [valve_topic(a) for a in AXES]
            if self.mode == 'lockstep':
                topics.append(CLOCK_TOPIC)
            self.guard = GraphGuard(self, 'plant', topics, on_conflict=self._on_conflict)
        self.run_end = RunEndRecord(self)     # /pneu/plant/run_end at the end (plant_run_end)
        self.scheduler = (LockstepScheduler(self, int(values['wait_for_subscribers']))
                          if self.mode == 'lockstep' else RealtimeScheduler(self))
        self.get_logger().info(
            f'{self.mode}: preset {self.params.name or values["preset"]!r}, period '
            f'{self.period_s * 1e3:g} ms'
            + (f', duration {duration_s:g} s' if self.final_step is not None else ''))

    def _on_change(self, name: str, value) -> None:
        """An accepted change after start-up (only the command timeout is writable)."""
        if name == 'command_timeout_s':
            self.command_timeout_s = float(value)

    # --- what the schedulers use ----------------------------------------------------
    def state_publisher(self, axis: str):
        return self._state_pubs[axis]

    def valve_subscription(self, axis: str):
        return self._valve_subs[axis]

    def start_stamps_now(self) -> None:
        """Stamp states from the node clock's time now on (real time: plant time = wall time)."""
        self._stamp_origin_ns = self.get_clock().now().nanoseconds

    def publish_state(self) -> int:
        """Publish the current reading, return its stamp [ns]: the state row in one ``tolist``,
        each message one pack of the run's layout (:func:`pneu_control.wire.pack_state`'s bytes)."""
        steps = self.plant.steps
        t_ns = self._stamp_origin_ns + steps * self.period_ns
        s = self.plant.state_row.tolist()
        if self._publish_clock is not None and (steps % self._clock_every == 0
                                                or steps == self.final_step):
            self._publish_clock(pack_clock(t_ns))
        sec, nanosec = divmod(t_ns, NS_PER_S)
        pack, frame, n, b = self._pack_state, self._frame, self._frame_len, STATE_AXIS
        self._publish_a(pack(CDR_LE, sec, nanosec, n, frame, s[X], s[V], s[P1], s[P2]))
        self._publish_b(pack(CDR_LE, sec, nanosec, n, frame,
                             s[b + X], s[b + V], s[b + P1], s[b + P2]))
        self.run_end.note(t_ns, steps)
        return t_ns

    def valid_voltage(self, axis: str, voltage: float) -> float | None:
        """The command's voltage (now held), or None if it is refused (logged).  The usual
        case is one comparison (false for NaN and outside 0-10 V, which take
        :func:`check_voltage` for the refusal; the model checks again).

        :param voltage: the command's ``voltage`` field [V].
        """
        try:
            if not 0.0 <= voltage <= 10.0:
                voltage = check_voltage(f'{valve_topic(axis)} voltage', voltage)
        except CommandError as error:
            self.refused_commands += 1
            self.get_logger().error(f'refused command: {error}; valve {axis} holds '
                                    f'{self.held[axis]:g} V', throttle_duration_sec=1.0)
            return None
        self.held[axis] = voltage
        return voltage

    def finish(self) -> None:
        self.finished = True
        if not self.done.done():
            self.done.set_result(True)

    def discovery_settled(self) -> bool:
        return self.guard is None or self.guard.settled

    # --- commands -------------------------------------------------------------------
    def _on_conflict(self, line: str) -> None:
        """Another twin shares the domain: say so once and stop (exit CONFLICT_EXIT)."""
        self.conflict = line
        self.get_logger().error(line)
        self.scheduler.stop()
        # no more states; the process exits when the guard's `failed` completes

    def _foreign(self, axis: str, msg: Command) -> bool:
        """True (and the run stopped) when a command answers another plant's states."""
        run = msg.frame_id
        if not run or run == self.run_id or not is_run_id(run):
            return False     # ours, or a client that claims no run
        what = (f'a command on {valve_topic(axis)} answers plant run {run}, not this '
                f'plant\'s run {self.run_id}')
        if self.guard is not None:
            self.guard.report(self.guard.run_conflict(what, valve_topic(axis)))
        else:
            self.get_logger().warning(f'ignored: {what}', throttle_duration_sec=1.0)
        return True

    def _on_valve(self, axis: str, data: bytes) -> None:
        """A command.  The usual one (little endian, this run's id) is one unpack of the run's
        layout; anything else takes the general decoding of :meth:`_on_other_command`."""
        if self.finished or self.conflict:
            return
        try:
            head, _sec, _nanosec, strlen, raw, voltage, sec, nanosec = self._unpack_command(data)
        except struct.error:
            pass        # too short for this layout: the general path says why
        else:
            if raw == self._frame and strlen == self._frame_len and head == CDR_LE:
                self.scheduler.on_valve(axis, sec * NS_PER_S + nanosec, voltage)
                return
        self._on_other_command(axis, data)

    def _on_other_command(self, axis: str, data: bytes) -> None:
        try:
            msg = unpack_command(data)
        except WireError as error:
            self.refused_commands += 1
            self.get_logger().error(f'refused command on {valve_topic(axis)}: {error}',
                                    throttle_duration_sec=1.0)
            return
        if msg.frame_id == self.run_id or not self._foreign(axis, msg):
            self.scheduler.on_valve(axis, msg.state_stamp_ns, msg.voltage)

    # --- the end of a run -----------------------------------------------------------
    def summary(self) -> str:
        """One line of run figures (logged on exit)."""
        return self.scheduler.summary()

    def last_words(self) -> str:
        return f'[pneu_plant] {self.summary()}'

    def end_run(self, _executor, stop) -> None:
        """After the spin (:func:`pneu_control.runtime.run`)."""
        self.wrap_up(stopped=stop.done())

    def wrap_up(self, stopped: bool) -> None:
        """After the spin, unless a rival ended it: wait (bounded) for the last states to
        be acknowledged, after a stop signal too (leaving at once takes with it what a
        lagging recorder has not received: a bag ending early, no gap to count)."""
        if self.conflict is None and (self.done.done() or stopped):
            self.flush(FLUSH_STOPPED_S if stopped else FLUSH_DONE_S)
        self.run_end.publish(self)     # after the flush: the record follows the last states

    def flush(self, timeout_s: float = FLUSH_DONE_S) -> bool:
        """Wait until the readers of the states and ``/clock`` acknowledged, ``timeout_s``
        [s] at most in all; one line if not (the bag's tail check shows what is missing)."""
        pubs = list(self._state_pubs.values())
        if self._clock_pub is not None:
            pubs.append(self._clock_pub)
        acked = wait_acked(pubs, timeout_s)
        if not acked:
            self.get_logger().warning(f'the last states or /clock ticks were not acknowledged '
                                      f'by every reader '
                                      f'within {timeout_s:g} s: a recording may miss its tail')
        return acked


def main(args=None) -> int:
    return run_node('plant', PlantNode, args)


if __name__ == '__main__':
    sys.exit(main())
