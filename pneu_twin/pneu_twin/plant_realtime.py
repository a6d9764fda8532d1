"""The plant node's real-time scheduler: a wall-clock loop with a zero-order hold.

A steady-clock timer at the period steps the plant with the latest valid commands and
publishes the new state; plant time follows the wall clock (a late tick integrates
every period that is due and publishes the states of at most the last
:data:`MAX_CATCH_UP` of them; more is an overrun, logged and counted, and leaves a gap
in the published states, never a shifted clock).  A valve whose last command is older
than ``command_timeout_s`` (or that never had one) is driven to 5 V (spool centred)
and that is logged once, until commands come back.  The summary gives the achieved
period, the delay from a state's publication to the receipt of the command answering
it (p50/p99/max), how many times each valve was centred by the timeout and the
longest gap between two commands of each valve.
"""
from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from pneu_control.contract import AXES
from pneu_control.logic import VALVE_CENTRE_V

from pneu_twin.plant_host import PlantHost

if TYPE_CHECKING:
    from pneu_control.wire import Command

MAX_CATCH_UP = 20           # states published at most by one late tick
ANSWER_MEMORY = 1000        # periods a state's publication time is kept for its answers


class RealtimeScheduler:
    """Steps ``node.plant`` on a wall-clock timer.

    :param node: the plant node (its plant, publishers, logger, clocks and
        ``command_timeout_s``, which a parameter change may update).
    """

    def __init__(self, node: PlantHost) -> None:
        self._node = node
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
        self._started = False
        self._t0 = 0.0
        self.overruns = 0
        self.unpublished_states = 0
        self._timer = node.create_timer(node.period_s, self._tick, clock=node.steady_clock)

    def stop(self) -> None:
        """No more steps (another twin on the domain)."""
        self._timer.cancel()

    def _tick(self) -> None:
        node = self._node
        if not self._started and not node.discovery_settled():
            return      # another twin on the domain would get (and answer) our states
        now = time.monotonic()
        self._ticks.append(now)
        if not self._started:
            self._started = True
            self._t0 = now
            node.start_stamps_now()
            self._published_at[node.publish_state()] = time.monotonic()
            return
        # plant time follows the wall clock: step every period that is due.  A late tick
        # publishes each state it catches up, up to MAX_CATCH_UP; beyond, the physics
        # still integrates every due period (plant time = wall time, so stamps stay true)
        # but only the last MAX_CATCH_UP states are published: an overrun, counted and
        # logged, and a gap in the published states that a bag reader can see.
        due = int((now - self._t0) / node.period_s) - node.plant.steps
        if due > MAX_CATCH_UP:
            self.overruns += 1
            self.unpublished_states += due - MAX_CATCH_UP
            node.get_logger().warning(
                f'realtime: {due} periods late; integrating them, publishing the last '
                f'{MAX_CATCH_UP}', throttle_duration_sec=1.0)
        for k in range(max(due, 0)):
            self._step(now, publish=k >= due - MAX_CATCH_UP)
            if node.final_step is not None and node.plant.steps >= node.final_step:
                self._timer.cancel()
                node.finish()
                return

    def _voltage(self, axis: str, now: float) -> float:
        """The held command of ``axis``, or 5 V when it is older than the timeout."""
        node = self._node
        last = self._last_rx[axis]
        if last is not None and now - last <= node.command_timeout_s:
            return node.held[axis]
        if not self._timed_out[axis] or (last is None and not self._never_logged[axis]):
            if last is None:
                node.get_logger().warning(f'valve {axis}: no command yet; centred (5 V)')
                self._never_logged[axis] = True
            else:
                self._timeouts += 1
                self._timeouts_per_valve[axis] += 1
                node.get_logger().error(
                    f'valve {axis}: last command {now - last:.4f} s old > '
                    f'command_timeout_s {node.command_timeout_s:g} s; centred (5 V)')
        self._timed_out[axis] = True
        return VALVE_CENTRE_V

    def _step(self, now: float, publish: bool = True) -> None:
        node = self._node
        node.plant.step(*(self._voltage(axis, now) for axis in AXES))
        if not publish:
            return
        t_ns = node.publish_state()
        self._step_times.append(now)
        self._published_at[t_ns] = time.monotonic()
        old = t_ns - ANSWER_MEMORY * node.period_ns
        self._published_at.pop(old, None)
        self._answered.pop(old, None)

    def on_valve(self, axis: str, msg: Command) -> None:
        """A command of ``axis``: held from now on if valid; its answer delay noted."""
        now = time.monotonic()
        t_ns = msg.state_stamp_ns
        sent = self._published_at.get(t_ns)
        if sent is not None:
            seen = self._answered.setdefault(t_ns, set())
            if axis not in seen:
                seen.add(axis)
                self._delays.append(now - sent)
        if self._node.valid_voltage(axis, msg) is None:
            return      # refused: the held command keeps its age
        last = self._last_rx[axis]
        if last is not None and now - last > self._longest_gap_s[axis]:
            self._longest_gap_s[axis] = now - last
        self._last_rx[axis] = now
        if self._timed_out[axis]:
            self._timed_out[axis] = False
            self._node.get_logger().info(f'valve {axis}: commands arriving')

    def summary(self) -> str:
        """One line of run figures."""
        node = self._node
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
        return (f'realtime summary: {node.plant.steps} steps, {period}, {delay}, '
                f'timeouts {self._timeouts} (centred by command_timeout_s '
                f'{node.command_timeout_s:g} s: {timeouts}), longest command gap {gaps}, '
                f'refused {node.refused_commands}, overruns {self.overruns} '
                f'({self.unpublished_states} states integrated but not published)')
