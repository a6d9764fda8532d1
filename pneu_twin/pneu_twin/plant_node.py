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
Parameters: :data:`PARAMETERS`.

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

import dataclasses
import sys
import time
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg

from pneu_control.contract import (AXES, CLOCK_PERIOD_S, CLOCK_TOPIC, COMMAND_TIMEOUT_S,
                                   CONTROL_PERIOD_S,
                                   STATE_QOS as STATE_QOS_SPEC, VALVE_QOS as VALVE_QOS_SPEC,
                                   state_topic, valve_topic)
from pneu_control.graph_guard import CHECK_GRAPH, GraphGuard, is_run_id, new_run_id
from pneu_control.logic import STROKE_RANGE, VALVE_CENTRE_V
from pneu_control.node_parameters import declare
from pneu_control.parameters import ParamSpec, Range
from pneu_control.qos import CLOCK_QOS, VALVE_QOS, overridable, profile
from pneu_control.runtime import StartupError, run_node
from pneu_control.stamps import set_stamp
from pneu_control.wire import Command, WireError, frame_bytes, pack_state, unpack_command
from pneu_interfaces.msg import CylinderState, ValveCommand
from pneu_twin.model.params import ParameterError, load_params
from pneu_twin.model.plant import CommandError, Plant, check_voltage
from pneu_twin.plant_lockstep import LockstepScheduler
from pneu_twin.plant_realtime import RealtimeScheduler
from pneu_twin.plant_run_end import RunEndRecord

MODES = ('lockstep', 'realtime')
# the twin's default (pneu_control.contract, where the measurements behind it are noted)
DEFAULT_COMMAND_TIMEOUT_S = COMMAND_TIMEOUT_S
REALTIME_VALVE_DEPTH = 1     # keep-last depth of the plant's valve readers in real time
POSITION_RANGE = Range(0.0, STROKE_RANGE.high)    # an initial position [m], before the preset's stroke

PARAMETERS = (
    ParamSpec('preset', str, 'paper', "plant parameter set: a preset name (e.g. 'paper') or a "
              'YAML file path'),
    ParamSpec('mode', str, 'realtime', "'lockstep': sim time, the plant owns /clock and "
              "advances when both valves answered; 'realtime': wall-clock loop, zero-order hold",
              choices=MODES),
    ParamSpec('period_s', float, CONTROL_PERIOD_S, 'control period [s]: one plant step',
              range=Range(0.0, 1.0, low_open=True)),
    *(ParamSpec(f'initial_position_{axis}_m', float, None,
                f"initial piston position of cylinder {axis.upper()} [m] (unset: the "
                "preset's), in [0, stroke]", range=POSITION_RANGE) for axis in AXES),
    ParamSpec('command_timeout_s', float, DEFAULT_COMMAND_TIMEOUT_S,
              'realtime: a valve command older than this [s] drives that valve to 5 V '
              '(centred). Default 1 s: about 3x the longest gap between two commands of '
              'healthy controllers measured with two busy CPU loops beside the graph on 2 '
              'shared cores (348 ms; up to 285 ms without the loops)',
              range=Range(0.0, 3600.0, low_open=True), read_only=False),
    dataclasses.replace(CHECK_GRAPH, description=(
        'stop (exit status 3) when another node publishes the states, /clock or the valve '
        'commands on this ROS domain: a second twin; false only for tests that inject '
        'commands')),
    ParamSpec('duration_s', float, 0.0, 'stop after this much plant time [s] and exit 0; '
              '0 = run until stopped', range=Range(0.0, 1e6)),
    ParamSpec('state_history_depth', int, STATE_QOS_SPEC.depth, 'keep-last depth of the state '
              'publishers: how many periods a reader outside the handshake (recorder, test) '
              'may lag without losing states', range=Range(1, 1_000_000)),
    ParamSpec('wait_for_subscribers', int, 1, 'lockstep: matched subscriptions each state '
              'topic needs before step 0 (1 = the controller; 2 = the controller and a '
              'recorder)', range=Range(1, 100)),
)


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
        self.params = _plant_params(values)
        self.plant = Plant(self.params, self.period_s)
        # load the compiled kernel now (a scratch plant), not in the first period
        Plant(self.params, self.period_s).step(VALVE_CENTRE_V, VALVE_CENTRE_V)

        self.done = Future()
        self.conflict: str | None = None
        # the identity of this run, in header.frame_id of every state; controllers echo
        # it, so a command answering another plant is recognised (graph_guard)
        self.run_id = new_run_id()
        # states out, commands in as CDR bytes (pneu_control.wire: no message objects)
        self._frame = frame_bytes(self.run_id)
        self._clock_msg = ClockMsg()
        # /clock every CLOCK_PERIOD_S of sim time (pneu_control.contract), at least every step
        self._clock_every = max(1, int(round(CLOCK_PERIOD_S / self.period_s)))
        state_qos = profile(STATE_QOS_SPEC, depth=int(values['state_history_depth']))
        # QoS overrides (`-p qos_overrides./pneu/a/valve.subscription.reliability:=...`) so
        # the plant can stand in for a rig whose drivers use other profiles
        self._state_pubs = {axis: self.create_publisher(CylinderState, state_topic(axis), state_qos,
                                                        qos_overriding_options=overridable())
                            for axis in AXES}
        self._clock_pub = (self.create_publisher(ClockMsg, CLOCK_TOPIC, CLOCK_QOS)
                           if self.mode == 'lockstep' else None)
        # real time holds only the newest command of each valve, so its reader keeps the
        # last REALTIME_VALVE_DEPTH: a plant behind its commands on a loaded machine skips
        # the older ones instead of working through seconds of them while its timer waits
        # behind them in the EventsExecutor's queue (issue 12: 8.5 s without a tick).
        # Lock-step needs every answer.
        valve_qos = (VALVE_QOS if self.mode == 'lockstep'
                     else profile(VALVE_QOS_SPEC, depth=REALTIME_VALVE_DEPTH))
        self._valve_subs = {
            axis: self.create_subscription(ValveCommand, valve_topic(axis),
                                           lambda data, a=axis: self._on_valve(a, data), valve_qos,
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
        """Publish the plant's current reading; returns its stamp [ns]."""
        t_ns = self._stamp_origin_ns + self.plant.steps * self.period_ns
        reading = self.plant.reading()
        if self._clock_pub is not None and (self.plant.steps % self._clock_every == 0
                                            or self.plant.steps == self.final_step):
            set_stamp(self._clock_msg.clock, t_ns)
            self._clock_pub.publish(self._clock_msg)
        for axis, value in zip(AXES, (reading.a, reading.b)):
            self._state_pubs[axis].publish(pack_state(
                t_ns, self._frame, value.position_m, value.velocity_m_s, value.pressure_cap_pa,
                value.pressure_rod_pa))
        self.run_end.note(t_ns, self.plant.steps)
        return t_ns

    def valid_voltage(self, axis: str, msg: Command) -> float | None:
        """The command's voltage (now held), or None if it is refused (logged)."""
        try:
            voltage = check_voltage(f'{valve_topic(axis)} voltage', msg.voltage)
        except CommandError as error:
            self.refused_commands += 1
            self.get_logger().error(f'refused command: {error}; valve {axis} holds '
                                    f'{self.held[axis]:g} V', throttle_duration_sec=1.0)
            return None
        self.held[axis] = voltage
        return voltage

    def finish(self) -> None:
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
        if self.done.done() or self.conflict:
            return
        try:
            msg = unpack_command(data)
        except WireError as error:
            self.refused_commands += 1
            self.get_logger().error(f'refused command on {valve_topic(axis)}: {error}',
                                    throttle_duration_sec=1.0)
            return
        if not self._foreign(axis, msg):
            self.scheduler.on_valve(axis, msg)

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
            self.flush(1.5 if stopped else 2.0)
        self.run_end.publish(self)     # after the flush: the record follows the last states

    def flush(self, timeout_s: float = 2.0) -> None:
        """Wait until the state readers acknowledged, ``timeout_s`` [s] at most in all."""
        deadline = time.monotonic() + timeout_s
        for pub in self._state_pubs.values():
            pub.wait_for_all_acked(Duration(seconds=max(0.0, deadline - time.monotonic())))


def _plant_params(values: dict[str, Any]):
    """The preset with the initial positions given as parameters (unset: the preset's)."""
    try:
        params = load_params(values['preset'])
    except ParameterError as error:
        raise StartupError(f'parameter preset: {error}') from None
    overrides = {f'position_{axis}_m': float(values[f'initial_position_{axis}_m'])
                 for axis in AXES if values[f'initial_position_{axis}_m'] is not None}
    if not overrides:
        return params
    try:
        return dataclasses.replace(params, initial=dataclasses.replace(params.initial, **overrides))
    except ParameterError as error:
        raise StartupError(f'parameter initial_position_*: {error}') from None


def main(args=None) -> int:
    return run_node('plant', PlantNode, args)


if __name__ == '__main__':
    sys.exit(main())
