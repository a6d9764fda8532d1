"""The ``main()`` of a twin node, as ros2/examples (jazzy) writes it, in one place.

``rclpy.init``, build the node, spin, stop cleanly on Ctrl-C, SIGTERM or an external
shutdown, destroy the node, ``try_shutdown``.  A node that refuses a parameter at
start-up prints one line naming it and the allowed range, and exits 1.  A node with a
:class:`~pneu_control.graph_guard.GraphGuard` as its ``guard`` attribute stops when the
guard finds another twin on the domain, and exits with ``CONFLICT_EXIT``.

Signals: rclpy's own SIGINT/SIGTERM handlers shut the context down at once, under
the executor's feet: a timer or subscription callback already dispatched then
publishes on a dead context and rclpy logs FATAL "publisher's context is invalid"
with a traceback (seen at every Ctrl-C of a real-time plant).  So the nodes are
started without them (``SignalHandlerOptions.NO``) and :class:`StopSignals` turns
the first SIGINT or SIGTERM into a request that the spin loop sees between
callbacks; the node is then destroyed and the context shut down in that order.  A
second signal raises KeyboardInterrupt (stop now).
"""
from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from pneu_control.graph_guard import CONFLICT_EXIT
from pneu_control.qos import spin


class StopSignals:
    """SIGINT and SIGTERM as a request to stop (:meth:`done`), checked by the spin loop."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous = {s: signal.signal(s, self._handle) for s in self.SIGNALS}

    def _handle(self, signum: int, frame: Any) -> None:
        del frame
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum

    def done(self) -> bool:
        return self.signum is not None

    def restore(self) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)


class AnyDone:
    """Done when any of the given futures (anything with ``done()``) is."""

    def __init__(self, *things) -> None:
        self._things = [t for t in things if t is not None]

    def done(self) -> bool:
        return any(t.done() for t in self._things)


def init(args: Sequence[str] | None = None) -> StopSignals:
    """``rclpy.init`` without rclpy's signal handlers; returns this process's stop request."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    return StopSignals()


def run_node(name: str, make_node: Callable[[], Node],
             args: Sequence[str] | None = None) -> int:
    """Run one node until a stop signal or shutdown; returns the process exit status."""
    stop = init(args)
    try:
        node = make_node()
    except InvalidParameterValueException as error:
        print(f'{name}: error: {error}', file=sys.stderr)
        stop.restore()
        rclpy.try_shutdown()
        return 1
    guard = getattr(node, 'guard', None)
    try:
        spin(node, until=AnyDone(stop, None if guard is None else guard.failed))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        stop.restore()
    return CONFLICT_EXIT if guard is not None and guard.conflict else 0
