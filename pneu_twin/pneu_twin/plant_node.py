"""Plant node: both cylinders of the twin on the wire (``ros2 run pneu_twin plant``).

Wraps :class:`pneu_twin.model.plant.Plant` (the model core; no physics here).
Publishes ``/pneu/a/state`` and ``/pneu/b/state`` (``CylinderState``, header.stamp =
plant time = steps * period: from 0 in lock-step sim time; in real time from the
node clock's time at the first tick, so states, setpoints and a recorder share the
wall clock as they would on the rig), subscribes ``/pneu/a/valve`` and
``/pneu/b/valve``.  QoS: :mod:`pneu_control.qos`.

Modes (parameter ``mode``):

``lockstep`` (sim time; the plant owns ``/clock``)
    Step k: publish ``/clock`` = t_k and the two states stamped t_k; wait until both
    valves answered (``ValveCommand.state_stamp`` == t_k); hold those commands for one
    period and integrate to k+1.  This is the loop of
    :func:`pneu_twin.model.closed_loop.simulate`, so the graph reproduces it.  A command
    whose stamp is not t_k is ignored (a repeat of an accepted answer at debug level,
    anything else logged as stale).  Start-up: the plant waits until each state
    topic has ``wait_for_subscribers`` matched subscriptions and each valve topic a
    matched publisher, then publishes state 0 and republishes it every 0.1 s until both
    controllers have answered it (a controller that has not seen a setpoint yet may
    stay silent, see its ``wait_for_setpoint``), so nothing is lost at start; state 0
    may therefore appear more than once on the wire (key states by stamp).  While
    waiting it says what for every 2 s.
``realtime`` (wall clock)
    A steady-clock timer at the period steps the plant with the latest valid
    commands (zero-order hold) and publishes the new state; plant time follows the
    wall clock (a late tick integrates every period that is due and publishes the
    states of at most the last MAX_CATCH_UP of them; more is an overrun, logged and
    counted, and leaves a gap in the published states, never a shifted clock).  A valve whose last
    command is older than ``command_timeout_s`` (or that never had one) is driven to
    5 V (spool centred) and that is logged once, until commands come back (default
    1 s, chosen from measured gaps: see DEFAULT_COMMAND_TIMEOUT_S).  On exit the
    node logs the achieved period, the delay from a state's publication to the
    receipt of the command answering it (p50/p99/max), how many times each valve was
    centred by the timeout and the longest gap between two commands of each valve.

One twin per domain (:mod:`pneu_control.graph_guard`; parameter ``check_graph``):
the plant checks every 0.5 s that it is the only publisher of the states (and of
``/clock``) and that each valve has one publisher, writes a random run id into
``header.frame_id`` of its states, and refuses a command echoing another run's id.
It publishes nothing until discovery has had 1 s to find a rival.  On a rival it
logs one line naming the ``ROS_DOMAIN_ID`` and the other node and exits 3.

In both modes a NaN or out-of-range (outside 0-10 V) command is refused with a log
and that valve's last valid command holds (5 V before any).  With ``duration_s`` > 0
the plant stops after that much plant time (lock-step: after publishing the state
at t = duration) and the process exits 0.
"""
from __future__ import annotations

import dataclasses
import math
import sys
import time
from typing import Any

import numpy as np
import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterValueException, ParameterUninitializedException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg

from pneu_control.graph_guard import CONFLICT_EXIT, GraphGuard, is_run_id, new_run_id
from pneu_control.logic import VALVE_CENTRE_V
from pneu_control.runtime import AnyDone, init
from pneu_control.qos import (AXES, CLOCK_QOS, CLOCK_TOPIC, STATE_QOS, VALVE_QOS, set_stamp,
                              spin, stamp_ns, state_topic, valve_topic)
from pneu_interfaces.msg import CylinderState, ValveCommand
from pneu_twin.model.params import ParameterError, load_params
from pneu_twin.model.plant import CommandError, Plant, check_voltage

MODES = ('lockstep', 'realtime')
STARTUP_REPUBLISH_S = 0.1
# Default age [s] of the last valve command beyond which real time centres the valve.
# From measured gaps between two commands of healthy controllers (benchmarks/
# bench_graph.py part 4, 10 s real-time runs on the 2 shared cores, other work beside,
# load average 4-17): up to 126-285 ms as the machine was, 327-348 ms with two busy CPU
# loops beside (a descheduled controller); 0.1 s tripped in both.  1 s is about 3x
# the worst gap, and tripped in none of those runs.  It
# bounds how long a dead controller's last command holds; it cannot bound the travel
# (the preset moves at up to 1.3 m/s: a full stroke takes about 0.3 s).
DEFAULT_COMMAND_TIMEOUT_S = 1.0
WAIT_REPORT_S = 2.0
MAX_CATCH_UP = 20


class StartupError(Exception):
    """A parameter combination the plant cannot run with (printed, exit status 1)."""


def _check_mode(value) -> str | None:
    return None if value in MODES else f'mode = {value!r} must be one of {", ".join(MODES)}'


def _check_range(name: str, low: float, high: float, low_open: bool = False):
    def check(value) -> str | None:
        ok = isinstance(value, (int, float)) and math.isfinite(value) and \
            (value > low if low_open else value >= low) and value <= high
        bracket = '(' if low_open else '['
        return None if ok else f'{name} = {value!r} is outside the allowed range {bracket}{low}, {high}]'
    return check


CHECKS = {
    'mode': _check_mode,
    'period_s': _check_range('period_s', 0.0, 1.0, low_open=True),
    'command_timeout_s': _check_range('command_timeout_s', 0.0, 3600.0, low_open=True),
    'duration_s': _check_range('duration_s', 0.0, 1e6),
    'initial_position_a_m': _check_range('initial_position_a_m', 0.0, 10.0),
    'initial_position_b_m': _check_range('initial_position_b_m', 0.0, 10.0),
}


def _float_range(low: float, high: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=low, to_value=high)]


class PlantNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        """:param kwargs: passed to ``rclpy.node.Node`` (a composed graph gives ``context``,
            ``cli_args`` with the node's name and parameters)."""
        super().__init__('pneu_plant', **kwargs)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._declare_parameters()
        get = lambda name: self.get_parameter(name).value  # noqa: E731
        self.mode = get('mode')
        self.period_s = float(get('period_s'))
        self._period_ns = int(round(self.period_s * 1e9))
        self._stamp_origin_ns = 0     # real time moves it to the clock's time at start
        if abs(self._period_ns * 1e-9 - self.period_s) > 1e-15:
            raise StartupError(f'period_s = {self.period_s!r} s is not a whole number of ns')
        self.command_timeout_s = float(get('command_timeout_s'))
        self.duration_s = float(get('duration_s'))
        self._final_step = int(round(self.duration_s / self.period_s)) if self.duration_s > 0 else None
        self._min_subscribers = int(get('wait_for_subscribers'))
        try:
            params = load_params(get('preset'))
        except ParameterError as error:
            raise StartupError(f'parameter preset: {error}') from None
        overrides = {}
        for axis in AXES:
            try:
                value = get(f'initial_position_{axis}_m')
            except ParameterUninitializedException:
                value = None     # not given: the preset's
            if value is not None:
                overrides[f'position_{axis}_m'] = float(value)
        if overrides:
            try:
                params = dataclasses.replace(
                    params, initial=dataclasses.replace(params.initial, **overrides))
            except ParameterError as error:
                raise StartupError(f'parameter initial_position_*: {error}') from None
        self.params = params
        self.plant = Plant(params, self.period_s)
        # load the compiled kernel now (a scratch plant), not in the first period
        Plant(params, self.period_s).step(VALVE_CENTRE_V, VALVE_CENTRE_V)

        self.done = Future()
        self.conflict: str | None = None
        # the identity of this run, in header.frame_id of every state; controllers echo
        # it, so a command answering another plant is recognised (graph_guard)
        self.run_id = new_run_id()
        self._state_msgs = {axis: CylinderState() for axis in AXES}
        for msg in self._state_msgs.values():
            msg.header.frame_id = self.run_id
        self._clock_msg = ClockMsg()
        state_qos = QoSProfile(depth=int(get('state_history_depth')), history=STATE_QOS.history,
                               reliability=STATE_QOS.reliability, durability=STATE_QOS.durability)
        # QoS overrides (`-p qos_overrides./pneu/a/valve.subscription.reliability:=...`) so
        # the plant can stand in for a rig whose drivers use other profiles
        overridable = QoSOverridingOptions.with_default_policies()
        self._state_pubs = {axis: self.create_publisher(CylinderState, state_topic(axis), state_qos,
                                                        qos_overriding_options=overridable)
                            for axis in AXES}
        self._clock_pub = (self.create_publisher(ClockMsg, CLOCK_TOPIC, CLOCK_QOS)
                           if self.mode == 'lockstep' else None)
        self._valve_subs = {
            axis: self.create_subscription(ValveCommand, valve_topic(axis),
                                           lambda msg, a=axis: self._on_valve(a, msg), VALVE_QOS,
                                           qos_overriding_options=overridable)
            for axis in AXES}
        # latest valid command per axis (5 V before any)
        self._held = {axis: VALVE_CENTRE_V for axis in AXES}
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.stale_commands = 0
        self.refused_commands = 0
        self.guard = None
        if get('check_graph'):
            topics = [state_topic(a) for a in AXES] + [valve_topic(a) for a in AXES]
            if self.mode == 'lockstep':
                topics.append(CLOCK_TOPIC)
            self.guard = GraphGuard(self, 'plant', topics, on_conflict=self._on_conflict)
        if self.mode == 'lockstep':
            self._init_lockstep()
        else:
            self._init_realtime()
        self.get_logger().info(
            f'{self.mode}: preset {params.name or get("preset")!r}, period {self.period_s * 1e3:g} ms'
            + (f', duration {self.duration_s:g} s' if self._final_step is not None else ''))

    # --- parameters ----------------------------------------------------------------
    def _declare_parameters(self) -> None:
        ro = dict(read_only=True)
        self.declare_parameter('preset', 'paper', ParameterDescriptor(
            description="plant parameter set: a preset name (e.g. 'paper') or a YAML file path",
            **ro))
        self.declare_parameter('mode', 'realtime', ParameterDescriptor(
            description="'lockstep': sim time, the plant owns /clock and advances when both "
                        "valves answered; 'realtime': wall-clock loop, zero-order hold",
            additional_constraints="'lockstep' or 'realtime'", **ro))
        self.declare_parameter('period_s', 1e-3, ParameterDescriptor(
            description='control period [s]: one plant step', additional_constraints='in (0, 1]',
            floating_point_range=_float_range(0.0, 1.0), **ro))
        for axis in AXES:
            self.declare_parameter(f'initial_position_{axis}_m', Parameter.Type.DOUBLE,
                                   ParameterDescriptor(
                description=f'initial piston position of cylinder {axis.upper()} [m] '
                            '(unset: the preset\'s), in [0, stroke]',
                floating_point_range=_float_range(0.0, 10.0), **ro))
        self.declare_parameter('command_timeout_s', DEFAULT_COMMAND_TIMEOUT_S, ParameterDescriptor(
            description='realtime: a valve command older than this [s] drives that valve to '
                        '5 V (centred). Default 1 s: about 3x the longest gap between two '
                        'commands of healthy controllers measured with two busy CPU loops '
                        'beside the graph on 2 shared cores (348 ms; up to 285 ms without '
                        'the loops)', additional_constraints='> 0',
            floating_point_range=_float_range(0.0, 3600.0)))
        self.declare_parameter('check_graph', True, ParameterDescriptor(
            description='stop (exit status 3) when another node publishes the states, '
                        '/clock or the valve commands on this ROS domain: a second twin; '
                        'false only for tests that inject commands', **ro))
        self.declare_parameter('duration_s', 0.0, ParameterDescriptor(
            description='stop after this much plant time [s] and exit 0; 0 = run until stopped',
            floating_point_range=_float_range(0.0, 1e6), **ro))
        self.declare_parameter('state_history_depth', STATE_QOS.depth, ParameterDescriptor(
            description='keep-last depth of the state publishers: how many periods a reader '
                        'outside the handshake (recorder, test) may lag without losing states',
            integer_range=[IntegerRange(from_value=1, to_value=1_000_000)], **ro))
        self.declare_parameter('wait_for_subscribers', 1, ParameterDescriptor(
            description='lockstep: matched subscriptions each state topic needs before step 0 '
                        '(1 = the controller; 2 = the controller and a recorder)',
            integer_range=[IntegerRange(from_value=1, to_value=100)], **ro))

    def _on_set_parameters(self, params) -> SetParametersResult:
        for param in params:
            check = CHECKS.get(param.name)
            if check and param.value is not None:
                reason = check(param.value)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
        for param in params:
            if param.name == 'command_timeout_s' and hasattr(self, 'command_timeout_s'):
                self.command_timeout_s = float(param.value)
        return SetParametersResult(successful=True)

    # --- common --------------------------------------------------------------------
    def _publish_state(self) -> int:
        """Publish the plant's current reading; returns its stamp [ns]."""
        t_ns = self._stamp_origin_ns + self.plant.steps * self._period_ns
        reading = self.plant.reading()
        if self._clock_pub is not None:
            set_stamp(self._clock_msg.clock, t_ns)
            self._clock_pub.publish(self._clock_msg)
        for axis, value in (('a', reading.a), ('b', reading.b)):
            msg = self._state_msgs[axis]
            set_stamp(msg.header.stamp, t_ns)
            msg.position = value.position_m
            msg.velocity = value.velocity_m_s
            msg.pressure_cap = value.pressure_cap_pa
            msg.pressure_rod = value.pressure_rod_pa
            self._state_pubs[axis].publish(msg)
        return t_ns

    def _valid_voltage(self, axis: str, msg: ValveCommand) -> float | None:
        """The command's voltage (now held), or None if it is refused (logged)."""
        try:
            voltage = check_voltage(f'{valve_topic(axis)} voltage', msg.voltage)
        except CommandError as error:
            self.refused_commands += 1
            self.get_logger().error(f'refused command: {error}; valve {axis} holds '
                                    f'{self._held[axis]:g} V', throttle_duration_sec=1.0)
            return None
        self._held[axis] = voltage
        return voltage

    def _finish(self) -> None:
        if not self.done.done():
            self.done.set_result(True)

    def _on_conflict(self, line: str) -> None:
        """Another twin shares the domain: say so once and stop (exit CONFLICT_EXIT)."""
        self.conflict = line
        self.get_logger().error(line)
        if self.mode == 'realtime':
            self._timer.cancel()
        # no more states; the process exits when the guard's `failed` completes

    def _foreign(self, axis: str, msg: ValveCommand) -> bool:
        """True (and the run stopped) when a command answers another plant's states."""
        run = msg.header.frame_id
        if not run or run == self.run_id or not is_run_id(run):
            return False     # ours, or a client that claims no run
        what = (f'a command on {valve_topic(axis)} answers plant run {run}, not this '
                f'plant\'s run {self.run_id}')
        if self.guard is not None:
            self.guard.report(self.guard.run_conflict(what, valve_topic(axis)))
        else:
            self.get_logger().warning(f'ignored: {what}', throttle_duration_sec=1.0)
        return True

    def _discovery_settled(self) -> bool:
        return self.guard is None or self.guard.settled

    def _on_valve(self, axis: str, msg: ValveCommand) -> None:
        if self.done.done() or self.conflict or self._foreign(axis, msg):
            return
        if self.mode == 'lockstep':
            self._on_valve_lockstep(axis, msg)
        else:
            self._on_valve_realtime(axis, msg)

    # --- lock-step -------------------------------------------------------------------
    def _init_lockstep(self) -> None:
        self._current_ns: int | None = None     # stamp of the state awaiting answers
        self._answers: dict[str, float | None] = {axis: None for axis in AXES}
        self._accepted_ns = {axis: -1 for axis in AXES}   # last answered stamp per axis
        self._last_progress = time.monotonic()
        self._last_report = 0.0
        self._t_first_step: float | None = None
        self._housekeeping = self.create_timer(STARTUP_REPUBLISH_S, self._lockstep_housekeeping,
                                               clock=self._steady)

    def _peers_ready(self) -> tuple[bool, str]:
        missing = [] if self._discovery_settled() else ['discovery to settle (graph check)']
        for axis in AXES:
            n_sub = self._state_pubs[axis].get_subscription_count()
            if n_sub < self._min_subscribers:
                missing.append(f'{state_topic(axis)} subscribers {n_sub}/{self._min_subscribers}')
            if self._valve_subs[axis].get_publisher_count() < 1:
                missing.append(f'a publisher on {valve_topic(axis)}')
        return not missing, ', '.join(missing)

    def _lockstep_housekeeping(self) -> None:
        if self.conflict:
            return
        now = time.monotonic()
        if self.plant.steps == 0 and self._current_ns is None:
            ready, missing = self._peers_ready()
            if not ready:
                if now - self._last_report >= WAIT_REPORT_S:
                    self.get_logger().info(f'step 0: waiting for peers: {missing}')
                    self._last_report = now
                return
            self.get_logger().info('peers matched; publishing state 0')
            self._current_ns = self._publish_state()
            self._last_progress = now
            return
        if self.plant.steps == 0:
            # republish state 0 until both controllers answered it
            self._publish_state()
        if now - self._last_progress >= WAIT_REPORT_S and now - self._last_report >= WAIT_REPORT_S:
            missing = [axis for axis in AXES if self._answers[axis] is None]
            self.get_logger().warning(
                f'step {self.plant.steps} (t = {self.plant.t_s:.6f} s): still waiting for the '
                f'answer of valve {", ".join(missing)}')
            self._last_report = now

    def _on_valve_lockstep(self, axis: str, msg: ValveCommand) -> None:
        if self.done.done():
            return      # answers to the final state are not awaited
        t_ns = stamp_ns(msg.state_stamp)
        if t_ns != self._current_ns or self._answers[axis] is not None:
            if t_ns == self._accepted_ns[axis] or (t_ns == self._current_ns):
                self.get_logger().debug(f'repeated answer of valve {axis} to {t_ns} ns')
                return
            self.stale_commands += 1
            current = 'none yet' if self._current_ns is None else f'{self._current_ns * 1e-9:.6f} s'
            self.get_logger().warning(
                f'ignored stale command on {valve_topic(axis)}: state_stamp '
                f'{t_ns * 1e-9:.6f} s, awaiting {current} ({self.stale_commands} so far)',
                throttle_duration_sec=1.0)
            return
        voltage = self._valid_voltage(axis, msg)
        self._answers[axis] = self._held[axis] if voltage is None else voltage
        self._accepted_ns[axis] = t_ns
        if self._answers['a'] is None or self._answers['b'] is None:
            return
        voltages = self._answers['a'], self._answers['b']
        self._answers = {a: None for a in AXES}
        if self._t_first_step is None:
            self._t_first_step = time.monotonic()
        self.plant.step(*voltages)
        self._current_ns = self._publish_state()
        self._last_progress = time.monotonic()
        if self._final_step is not None and self.plant.steps >= self._final_step:
            self._current_ns = None     # answers to the last state are not awaited
            self._finish()

    # --- real time --------------------------------------------------------------------
    def _init_realtime(self) -> None:
        self._last_rx = {axis: None for axis in AXES}     # monotonic receipt of last valid
        self._longest_gap_s = {axis: 0.0 for axis in AXES}   # between two valid commands
        self._timeouts_per_valve = {axis: 0 for axis in AXES}
        self._timed_out = {axis: True for axis in AXES}
        self._never_logged = {axis: False for axis in AXES}
        self._published_at: dict[int, float] = {}
        self._answered: dict[int, set] = {}
        self._ticks: list[float] = []
        self._step_times: list[float] = []
        self._delays: list[float] = []
        self._timeouts = 0
        self._started_rt = False
        self._t0_rt = 0.0
        self.overruns = 0
        self.unpublished_states = 0
        self._timer = self.create_timer(self.period_s, self._tick, clock=self._steady)

    def _tick(self) -> None:
        if not self._started_rt and not self._discovery_settled():
            return      # another twin on the domain would get (and answer) our states
        now = time.monotonic()
        self._ticks.append(now)
        if not self._started_rt:
            self._started_rt = True
            self._t0_rt = now
            self._stamp_origin_ns = self.get_clock().now().nanoseconds
            self._published_at[self._publish_state()] = time.monotonic()
            return
        # plant time follows the wall clock: step every period that is due.  A late tick
        # publishes each state it catches up, up to MAX_CATCH_UP; beyond, the physics
        # still integrates every due period (plant time = wall time, so stamps stay true)
        # but only the last MAX_CATCH_UP states are published: an overrun, counted and
        # logged, and a gap in the published states that a bag reader can see.
        due = int((now - self._t0_rt) / self.period_s) - self.plant.steps
        if due > MAX_CATCH_UP:
            self.overruns += 1
            self.unpublished_states += due - MAX_CATCH_UP
            self.get_logger().warning(
                f'realtime: {due} periods late; integrating them, publishing the last '
                f'{MAX_CATCH_UP}', throttle_duration_sec=1.0)
        for k in range(max(due, 0)):
            self._step_realtime(now, publish=k >= due - MAX_CATCH_UP)
            if self._final_step is not None and self.plant.steps >= self._final_step:
                self._timer.cancel()
                self._finish()
                return

    def _step_realtime(self, now: float, publish: bool = True) -> None:
        voltages = []
        for axis in AXES:
            last = self._last_rx[axis]
            if last is None or now - last > self.command_timeout_s:
                if not self._timed_out[axis] or (last is None and not self._never_logged[axis]):
                    if last is None:
                        self.get_logger().warning(f'valve {axis}: no command yet; centred (5 V)')
                        self._never_logged[axis] = True
                    else:
                        self._timeouts += 1
                        self._timeouts_per_valve[axis] += 1
                        self.get_logger().error(
                            f'valve {axis}: last command {now - last:.4f} s old > '
                            f'command_timeout_s {self.command_timeout_s:g} s; centred (5 V)')
                self._timed_out[axis] = True
                voltages.append(VALVE_CENTRE_V)
            else:
                voltages.append(self._held[axis])
        self.plant.step(*voltages)
        if not publish:
            return
        t_ns = self._publish_state()
        self._step_times.append(now)
        self._published_at[t_ns] = time.monotonic()
        old = t_ns - 1000 * self._period_ns
        self._published_at.pop(old, None)
        self._answered.pop(old, None)

    def _on_valve_realtime(self, axis: str, msg: ValveCommand) -> None:
        now = time.monotonic()
        t_ns = stamp_ns(msg.state_stamp)
        sent = self._published_at.get(t_ns)
        if sent is not None:
            seen = self._answered.setdefault(t_ns, set())
            if axis not in seen:
                seen.add(axis)
                self._delays.append(now - sent)
        if self._valid_voltage(axis, msg) is None:
            return      # refused: the held command keeps its age
        last = self._last_rx[axis]
        if last is not None and now - last > self._longest_gap_s[axis]:
            self._longest_gap_s[axis] = now - last
        self._last_rx[axis] = now
        if self._timed_out[axis]:
            self._timed_out[axis] = False
            self.get_logger().info(f'valve {axis}: commands arriving')

    def summary(self) -> str:
        """One line of run figures (logged on exit)."""
        if self.mode == 'lockstep':
            rate = ''
            if self._t_first_step is not None and self.plant.steps > 0:
                wall = time.monotonic() - self._t_first_step
                rate = f', {self.plant.steps / wall:.0f} steps/s'
            return (f'lockstep summary: {self.plant.steps} steps to t = {self.plant.t_s:.6f} s'
                    f'{rate}, stale commands {self.stale_commands}, refused {self.refused_commands}')
        ticks = np.diff(np.array(self._ticks)) * 1e3
        steps = np.array(self._step_times)
        delays = np.array(self._delays) * 1e3
        period = (f'achieved period {(steps[-1] - steps[0]) / (steps.size - 1) * 1e3:.4f} ms, '
                  f'timer interval p50 {np.percentile(ticks, 50):.4f} p99 '
                  f'{np.percentile(ticks, 99):.4f} max {ticks.max():.3f} ms'
                  if steps.size > 1 else 'no period')
        delay = (f'answer delay p50 {np.percentile(delays, 50):.4f} ms p99 '
                 f'{np.percentile(delays, 99):.4f} ms max {delays.max():.3f} ms (n {delays.size})'
                 if delays.size else 'no answers')
        timeouts = ' '.join(f'{a} {self._timeouts_per_valve[a]}' for a in AXES)
        gaps = ' '.join(f'{a} {self._longest_gap_s[a] * 1e3:.1f} ms' for a in AXES)
        return (f'realtime summary: {self.plant.steps} steps, {period}, {delay}, '
                f'timeouts {self._timeouts} (centred by command_timeout_s '
                f'{self.command_timeout_s:g} s: {timeouts}), longest command gap {gaps}, '
                f'refused {self.refused_commands}, overruns {self.overruns} '
                f'({self.unpublished_states} states integrated but not published)')

    def wrap_up(self, stopped: bool) -> None:
        """After the spin: a run that ended as asked (its duration, no stop signal, no
        rival) waits for its last states to be acknowledged, so readers have them."""
        if self.done.done() and self.conflict is None and not stopped:
            self.flush()

    def flush(self, timeout_s: float = 2.0) -> None:
        """Wait (bounded) until the subscribers acknowledged the last states."""
        for pub in self._state_pubs.values():
            pub.wait_for_all_acked(Duration(seconds=timeout_s))


def main(args=None) -> int:
    # without rclpy's signal handlers: they shut the context down under a running timer,
    # whose publish then fails with FATAL "publisher's context is invalid" (runtime.py)
    stop = init(args, 'plant')
    try:
        node = PlantNode()
    except (InvalidParameterValueException, StartupError) as error:
        print(f'plant: error: {error}', file=sys.stderr)
        stop.restore()
        rclpy.try_shutdown()
        return 1
    try:
        spin(node, until=AnyDone(node.done, stop, node.guard and node.guard.failed))
        node.wrap_up(stopped=stop.done())
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        print(f'[pneu_plant] {node.summary()}', file=sys.stderr, flush=True)
        stop.cleanup_started()
        node.destroy_node()
        rclpy.try_shutdown()
        stop.restore()
    return CONFLICT_EXIT if node.conflict else 0


if __name__ == '__main__':
    sys.exit(main())
