"""The plant node's lock-step scheduler: one step per pair of answers (sim time).

Step k: the plant publishes the two states stamped t_k (and ``/clock`` = t_k at
t = 0, every :data:`~pneu_control.contract.CLOCK_PERIOD_S` and at the last step), then
waits until both valves answered (``ValveCommand.state_stamp`` == t_k); it holds those
commands for one period and integrates to k+1.  This is the loop of
:func:`pneu_twin.model.closed_loop.simulate`, so the graph reproduces it.  A command
whose stamp is not t_k is ignored (a repeat of an accepted answer at debug level,
anything else logged as stale).

Start-up: the plant waits until each state topic has ``wait_for_subscribers`` matched
subscriptions and each valve topic a matched publisher, then publishes state 0 and
republishes it every :data:`STARTUP_REPUBLISH_S` until both controllers have answered it
(a controller that has not seen a setpoint yet may stay silent, see its
``wait_for_setpoint``), so nothing is lost at start; state 0 may therefore appear more
than once on the wire (key states by stamp).  While waiting it says what for every
:data:`WAIT_REPORT_S`.
"""
from __future__ import annotations

import time

from pneu_control.contract import AXES, state_topic, valve_topic

from pneu_twin.plant_host import PlantHost

STARTUP_REPUBLISH_S = 0.1   # state 0 is republished this often until answered [s]
WAIT_REPORT_S = 2.0         # a wait is reported this often [s]


class LockstepScheduler:
    """Steps ``node.plant`` when both valves answered the current state.

    :param node: the plant node (its plant, publishers, logger and steady clock).
    :param min_subscribers: matched subscriptions each state topic needs before step 0.
    """

    def __init__(self, node: PlantHost, min_subscribers: int) -> None:
        self._node = node
        self._min_subscribers = min_subscribers
        self._current_ns: int | None = None     # stamp of the state awaiting answers
        self._answers: dict[str, float | None] = {axis: None for axis in AXES}
        self._accepted_ns = {axis: -1 for axis in AXES}   # last answered stamp per axis
        # progress is seen by housekeeping (a step count that moved), not stamped per step
        self._last_progress = time.monotonic()
        self._progress_steps = 0
        self._last_report = 0.0
        self._t_first_step: float | None = None
        self._cpu_first_step = 0.0
        self._end: tuple[float, float] | None = None    # (monotonic, process CPU) at the end
        self.stale_commands = 0
        self._housekeeping = node.create_timer(STARTUP_REPUBLISH_S, self._housekeep,
                                               clock=node.steady_clock)

    def stop(self) -> None:
        """Another twin on the domain: nothing more is published (no timer to cancel:
        housekeeping returns early on a conflict)."""

    def _peers_ready(self) -> tuple[bool, str]:
        node = self._node
        missing = [] if node.discovery_settled() else ['discovery to settle (graph check)']
        for axis in AXES:
            n_sub = node.state_publisher(axis).get_subscription_count()
            if n_sub < self._min_subscribers:
                missing.append(f'{state_topic(axis)} subscribers {n_sub}/{self._min_subscribers}')
            if node.valve_subscription(axis).get_publisher_count() < 1:
                missing.append(f'a publisher on {valve_topic(axis)}')
        return not missing, ', '.join(missing)

    def _housekeep(self) -> None:
        node = self._node
        if node.conflict:
            return
        now = time.monotonic()
        if node.plant.steps == 0 and self._current_ns is None:
            ready, missing = self._peers_ready()
            if not ready:
                if now - self._last_report >= WAIT_REPORT_S:
                    node.get_logger().info(f'step 0: waiting for peers: {missing}')
                    self._last_report = now
                return
            node.get_logger().info('peers matched; publishing state 0')
            self._current_ns = node.publish_state()
            self._last_progress = now
            return
        if node.plant.steps == 0:
            # republish state 0 until both controllers answered it
            node.publish_state()
        if node.plant.steps != self._progress_steps:
            self._progress_steps, self._last_progress = node.plant.steps, now
        if now - self._last_progress >= WAIT_REPORT_S and now - self._last_report >= WAIT_REPORT_S:
            missing = [axis for axis in AXES if self._answers[axis] is None]
            node.get_logger().warning(
                f'step {node.plant.steps} (t = {node.plant.t_s:.6f} s): still waiting for the '
                f'answer of valve {", ".join(missing)}')
            self._last_report = now

    def on_valve(self, axis: str, t_ns: int, voltage: float) -> None:
        """A command of ``axis`` answering the state stamped ``t_ns`` [ns] with
        ``voltage`` [V]: the answer to the current state, or ignored.

        Twice per step: plain flags and one dict of answers reset in place; the usual
        voltage (within 0-10 V) is held here, anything else goes to the node's refusal."""
        node = self._node
        if node.finished:
            return      # answers to the final state are not awaited
        answers = self._answers
        if t_ns != self._current_ns or answers[axis] is not None:
            if t_ns == self._accepted_ns[axis] or (t_ns == self._current_ns):
                node.get_logger().debug(f'repeated answer of valve {axis} to {t_ns} ns')
                return
            self.stale_commands += 1
            current = 'none yet' if self._current_ns is None else f'{self._current_ns * 1e-9:.6f} s'
            node.get_logger().warning(
                f'ignored stale command on {valve_topic(axis)}: state_stamp '
                f'{t_ns * 1e-9:.6f} s, awaiting {current} ({self.stale_commands} so far)',
                throttle_duration_sec=1.0)
            return
        if 0.0 <= voltage <= 10.0:      # false for NaN: that takes the refusal
            node.held[axis] = voltage
        elif node.valid_voltage(axis, voltage) is None:
            voltage = node.held[axis]   # refused (logged): the valve holds its last
        answers[axis] = voltage
        self._accepted_ns[axis] = t_ns
        voltage_a, voltage_b = answers['a'], answers['b']
        if voltage_a is None or voltage_b is None:
            return
        answers['a'] = answers['b'] = None
        if self._t_first_step is None:
            self._t_first_step, self._cpu_first_step = time.monotonic(), time.process_time()
        node.plant.advance_period(voltage_a, voltage_b)
        self._current_ns = node.publish_state()
        if node.final_step is not None and node.plant.steps >= node.final_step:
            self._current_ns = None     # answers to the last state are not awaited
            self._end = time.monotonic(), time.process_time()
            node.finish()

    def summary(self) -> str:
        """One line of run figures."""
        plant = self._node.plant
        rate = ''
        if self._t_first_step is not None and plant.steps > 0:
            # from the first step to the last (or to now, when stopped); the CPU is this
            # process's (every node's, when composed)
            end, cpu_end = self._end or (time.monotonic(), time.process_time())
            rate = (f', {plant.steps / (end - self._t_first_step):.0f} steps/s, '
                    f'{(cpu_end - self._cpu_first_step) / plant.steps * 1e6:.0f} us cpu/step')
        return (f'lockstep summary: {plant.steps} steps to t = {plant.t_s:.6f} s'
                f'{rate}, stale commands {self.stale_commands}, '
                f'refused {self._node.refused_commands}')
