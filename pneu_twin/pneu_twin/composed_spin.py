"""Which executor spins a composed graph (a helper of :mod:`pneu_twin.composed`).

rclpy is imported inside the function, so importing this module costs nothing.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.executors import Executor

EXECUTORS = ('events', 'single')
# Chosen by measurement (benchmarks/bench_graph.py, lock-step 5 s, same run):
# see the composed graph's figures in the README's launch section.
DEFAULT_EXECUTOR = 'events'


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
