"""The plant node's real-time scheduler: a wall-clock loop with a zero-order hold.

A steady-clock timer at the period steps the plant with the latest valid commands and
publishes the new state; plant time follows the wall clock (a late tick integrates
every period that is due and publishes the states of at most the last
:data:`MAX_CATCH_UP` of them; more is an overrun, logged and counted, and leaves a gap
in the published states, never a shifted clock).

A command's age is judged by what it answers, not by when it is handed over: it
carries ``state_stamp``, the plant time of the state it answers, and plant time is
wall time since the start, so its age at plant time ``t`` is ``t - state_stamp``
however late DDS or a backed-up executor delivers it.  A command older than
``command_timeout_s`` on receipt (or answering no state published yet) is stale:
ignored, logged and counted, and it does not refresh its valve.  A valve whose held
command becomes older than ``command_timeout_s`` at the plant time of a step (or that
never had one) is driven to 5 V (spool centred) from that step on, and that is logged
once, until commands come back.  So a dead controller's valve is centred within the
timeout of the last state it answered (commands it sent before dying and the plant
took up to seconds later, on a loaded machine, no longer hold it open).

The summary gives the achieved period, the delay from a state's publication to the
receipt of the command answering it (p50/p99/max), how many times each valve was
centred by the timeout, the longest gap between the receipts of two accepted commands
of each valve, the stale commands of each valve and the oldest each valve's held
command got before the next replaced it (plant time - ``state_stamp``: the answer
delay plus the gap, the figure the timeout must exceed).
"""
from __future__ import annotations

import time

import numpy as np

from pneu_control.contract import AXES, valve_topic
from pneu_control.logic import VALVE_CENTRE_V

from pneu_twin.plant_host import PlantHost

MAX_CATCH_UP = 20           # states published at most by one late tick
ANSWER_MEMORY = 1000        # periods a state's publication time is kept for its answers


class RealtimeScheduler:
    """Steps ``node.plant`` on a wall-clock timer.

    :param node: the plant node (its plant, publishers, logger, clocks and
        ``command_timeout_s``, which a parameter change may update).
    """

    def __init__(self, node: PlantHost) -> None:
        self._node = node
        # plant time [ns] of the state the held command of each valve answers
        self._answered_ns: dict[str, int | None] = {axis: None for axis in AXES}
        self._last_rx = {axis: None for axis in AXES}  # monotonic receipt of last accepted
        self._longest_gap_s = {axis: 0.0 for axis in AXES}   # between two accepted commands
        # the oldest a held command got (plant time - state_stamp) before the next replaced
        # it: what the timeout sees, the answer delay plus the gap
        self._oldest_held_s = {axis: 0.0 for axis in AXES}
        self._timeouts_per_valve = {axis: 0 for axis in AXES}
        self._stale = {axis: 0 for axis in AXES}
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
        self._origin_ns = 0          # plant time 0 in stamp time [ns]
        self._latest_ns: int | None = None    # stamp of the latest published state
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
            self._origin_ns = self._publish()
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

    def _publish(self) -> int:
        """Publish the current state; its stamp [ns] (= plant time + origin)."""
        t_ns = self._node.publish_state()
        self._published_at[t_ns] = time.monotonic()
        self._latest_ns = t_ns
        return t_ns

    def _voltage(self, axis: str, t_ns: int) -> float:
        """The held command of ``axis`` at plant time ``t_ns`` (stamp time, ns), or 5 V
        when it answers a state older than the timeout (or there is none)."""
        node = self._node
        answered = self._answered_ns[axis]
        if answered is not None and (t_ns - answered) * 1e-9 <= node.command_timeout_s:
            return node.held[axis]
        if not self._timed_out[axis] or (answered is None and not self._never_logged[axis]):
            if answered is None:
                node.get_logger().warning(f'valve {axis}: no command yet; centred (5 V)')
                self._never_logged[axis] = True
            else:
                self._timeouts += 1
                self._timeouts_per_valve[axis] += 1
                node.get_logger().error(
                    f'valve {axis}: last command {(t_ns - answered) * 1e-9:.4f} s old > '
                    f'command_timeout_s {node.command_timeout_s:g} s; centred (5 V) '
                    f'(it answered state_stamp {answered * 1e-9:.6f} s; plant time '
                    f'{(t_ns - self._origin_ns) * 1e-9:.3f} s)')
        self._timed_out[axis] = True
        return VALVE_CENTRE_V

    def _step(self, now: float, publish: bool = True) -> None:
        node = self._node
        # the age is judged at the plant time of the step, so a late tick that
        # integrates many periods centres a valve at the period its command expired
        t_ns = self._origin_ns + node.plant.steps * node.period_ns
        node.plant.advance_period(*(self._voltage(axis, t_ns) for axis in AXES))
        if not publish:
            return
        t_ns = self._publish()
        self._step_times.append(now)
        old = t_ns - ANSWER_MEMORY * node.period_ns
        self._published_at.pop(old, None)
        self._answered.pop(old, None)

    def on_valve(self, axis: str, t_ns: int, voltage: float) -> None:
        """A command of ``axis`` answering the state stamped ``t_ns`` [ns] with ``voltage``
        [V]: its answer delay noted; held from now on if it answers a published state no
        older than the timeout and its voltage is valid."""
        node = self._node
        now = time.monotonic()
        sent = self._published_at.get(t_ns)
        if sent is not None:
            seen = self._answered.setdefault(t_ns, set())
            if axis not in seen:
                seen.add(axis)
                self._delays.append(now - sent)
        plant_now_ns = self._origin_ns + int(round((now - self._t0) * 1e9))
        age_s = (plant_now_ns - t_ns) * 1e-9
        if self._latest_ns is None or t_ns > self._latest_ns or \
                age_s > node.command_timeout_s:
            self._stale[axis] += 1
            why = ('it answers no published state' if self._latest_ns is None or
                   t_ns > self._latest_ns else
                   f'{age_s:.4f} s old > command_timeout_s {node.command_timeout_s:g} s')
            node.get_logger().warning(
                f'ignored stale command on {valve_topic(axis)}: state_stamp '
                f'{t_ns * 1e-9:.6f} s, {why} ({self._stale[axis]} so far)',
                throttle_duration_sec=1.0)
            return      # the held command keeps its age
        if node.valid_voltage(axis, voltage) is None:
            return      # refused: the held command keeps its age
        last = self._last_rx[axis]
        if last is not None and now - last > self._longest_gap_s[axis]:
            self._longest_gap_s[axis] = now - last
        self._last_rx[axis] = now
        held_ns = self._answered_ns[axis]
        if held_ns is not None and not self._timed_out[axis]:
            self._oldest_held_s[axis] = max(self._oldest_held_s[axis],
                                            (plant_now_ns - held_ns) * 1e-9)
        self._answered_ns[axis] = t_ns
        if self._timed_out[axis]:
            self._timed_out[axis] = False
            node.get_logger().info(f'valve {axis}: commands arriving')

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
        stale = ' '.join(f'{a} {self._stale[a]}' for a in AXES)
        oldest = ' '.join(f'{a} {self._oldest_held_s[a] * 1e3:.1f} ms' for a in AXES)
        return (f'realtime summary: {node.plant.steps} steps, {period}, {delay}, '
                f'timeouts {self._timeouts} (centred by command_timeout_s '
                f'{node.command_timeout_s:g} s: {timeouts}), longest command gap {gaps}, '
                f'stale commands {stale}, oldest held command {oldest}, '
                f'refused {node.refused_commands}, overruns {self.overruns} '
                f'({self.unpublished_states} states integrated but not published)')
