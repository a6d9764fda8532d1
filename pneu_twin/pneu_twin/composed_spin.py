"""How a composed graph is spun: the executor, the recorder's pump, the stop test.

Helpers of :mod:`pneu_twin.composed` (see its docstring for why the recorder has an
executor of its own).  rclpy is imported inside the functions, so importing this
module costs nothing.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.executors import Executor
    from rclpy.node import Node

EXECUTORS = ('events', 'single')
# Chosen by measurement (benchmarks/bench_graph.py, lock-step 5 s, same run):
# see DEFAULT_EXECUTOR's note in the README's launch section.
DEFAULT_EXECUTOR = 'events'


class When:
    """``done()`` from a function, for :func:`~pneu_control.qos.spin_executor`.

    :param every: look at ``test`` on every ``every``-th call only (and at least every
        0.1 s: an idle loop asks once per ``spin_once`` timeout): the spin loop asks
        after each callback, and the full test (stop, plant, guards, bag) cost 7 % of a
        lock-step step's CPU when asked each time (cProfile); 16 callbacks are 4 steps.
    """

    def __init__(self, test: Callable[[], bool], every: int = 1) -> None:
        self._test = test
        self._every = every
        self._calls = 0
        self._last = time.monotonic()

    def done(self) -> bool:
        self._calls += 1
        if self._calls % self._every and time.monotonic() - self._last < 0.1:
            return False
        self._last = time.monotonic()
        return self._test()


def make_executor(kind: str, context: Context) -> Executor:
    """One executor for every node: ``'events'`` (rclpy's EventsExecutor, C++) or
    ``'single'`` (the SingleThreadedExecutor).

    :raises ValueError: another ``kind``.
    """
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == 'single':
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'executor = {kind!r} must be one of {", ".join(EXECUTORS)}')


# How often the recorder takes what has arrived, with the EventsExecutor [s, steady
# clock]: each pump is one wait-set build of the recorder's own executor and then its
# ready callbacks, each taking every sample waiting on its subscription (at 5,000
# steps/s, 100 steps' worth); the reader histories hold 10 s (qos.STATE_QOS depth).
PUMP_PERIOD_S = 0.02
PUMP_MAX_CALLBACKS = 256     # per pump, so one pump cannot starve the graph


class RecorderPump:
    """The recorder, taken from the graph's thread (see the module docstring for why).

    The recorder node has a SingleThreadedExecutor of its own that nothing spins
    continuously; a steady timer of a helper node in the graph's executor runs that
    executor's ready callbacks every :data:`PUMP_PERIOD_S`.  So only the bag
    writer's thread competes with the graph for the interpreter lock.  (A thread
    spinning the recorder was tried first: 197 steps/s against 550 without a recorder
    at load 7; this pump 90 against 334 at load 12: no clear gain, bench_graph.py.)

    :param recorder: the recorder node (of ``context``).
    :param helper: a node in the graph's executor, for the timer.
    """

    def __init__(self, recorder: Node, helper: Node) -> None:
        from rclpy.clock import Clock, ClockType
        from rclpy.executors import SingleThreadedExecutor
        self.executor = SingleThreadedExecutor(context=recorder.context)
        self.executor.add_node(recorder)
        self._timer = helper.create_timer(PUMP_PERIOD_S, self.pump,
                                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def pump(self) -> None:
        """Run the recorder's ready callbacks (none waiting: one wait-set build)."""
        from rclpy.executors import TimeoutException
        for _ in range(PUMP_MAX_CALLBACKS):
            try:
                handler, _entity, _node = self.executor.wait_for_ready_callbacks(timeout_sec=0)
            except TimeoutException:
                return
            handler()
            if handler.exception() is not None:
                raise handler.exception()

    def stop(self) -> None:
        """No more pumps (the owner drains the recorder); idempotent."""
        self._timer.cancel()
