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

A stop that hangs: destroying the node and shutting the context down take
milliseconds, but a thread stuck inside C code (an rmw call, an executor's wait) runs
no Python signal handler, so neither the stop request nor the launcher's SIGTERM would
ever be seen and the launcher would have to SIGKILL the node.  The signal's wake-up
byte is therefore also read by a watchdog thread, which does not depend on the main
thread: if the process is still alive :data:`STOP_DEADLINE_S` after the first stop
signal it prints one line and every thread's stack (so the log says where it hung)
and ends the process with :data:`STOP_HUNG_EXIT`.  By then the node has done its job
(a controller's last command is sent): the launcher reports the status as a warning,
not as a failed run.
"""
from __future__ import annotations

import faulthandler
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from pneu_control.graph_guard import CONFLICT_EXIT
from pneu_control.spinning import spin_executor


# A clean stop takes well under a second even on a loaded 2-core machine; the launcher
# escalates to SIGTERM after 5 s (pneu_twin.launcher.GRACE_S), so the watchdog acts first.
STOP_DEADLINE_S = 4.0
# Exit status of a node whose clean-up hung after a stop request (see the module doc).
STOP_HUNG_EXIT = 4


class StopWatchdog:
    """Ends this process if it is still alive ``deadline_s`` after a stop signal.

    Reads the signal wake-up fd (:func:`signal.set_wakeup_fd`), which the interpreter
    writes from its C-level handler, so it sees the signal even while the main thread
    is stuck in C code and runs no Python handler.

    :param name: the node's name for the one-line report.
    :param deadline_s: time from the first stop signal to the forced exit [s].
    """

    def __init__(self, name: str, deadline_s: float = STOP_DEADLINE_S,
                 signals: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM)) -> None:
        self.name = name
        self.deadline_s = deadline_s
        self._signals = set(signals)
        self._lock = threading.Lock()
        self._armed = False
        self._disarmed = threading.Event()     # set: the clean-up completed, no exit
        self._read, write = socket.socketpair()
        write.setblocking(False)
        self._write = write
        self._previous_fd = signal.set_wakeup_fd(write.fileno(), warn_on_full_buffer=False)
        threading.Thread(target=self._watch, name='stop-watchdog', daemon=True).start()

    def _watch(self) -> None:
        while True:
            try:
                data = self._read.recv(64)
            except OSError:
                return
            if not data:
                return
            if self._signals.intersection(data):
                self.arm()

    def arm(self) -> None:
        """Start the deadline now (at a stop signal, or when clean-up begins); idempotent."""
        with self._lock:
            if self._armed:
                return
            self._armed = True
        threading.Thread(target=self._expire, name='stop-deadline', daemon=True).start()

    def _expire(self) -> None:
        if self._disarmed.wait(self.deadline_s):
            return      # the clean-up completed in time (disarm)
        print(f'{self.name}: warning: still not stopped {self.deadline_s:g} s after the stop '
              'began (stuck in ROS clean-up); ending without it. Stacks:',
              file=sys.__stderr__, flush=True)
        faulthandler.dump_traceback(file=sys.__stderr__, all_threads=True)
        os._exit(STOP_HUNG_EXIT)

    @property
    def armed(self) -> bool:
        return self._armed and not self._disarmed.is_set()

    def disarm(self) -> None:
        """The clean-up completed: cancel the deadline (the process lives on, e.g. a
        Python caller of a composed graph doing more work).  Idempotent."""
        self._disarmed.set()

    def close(self) -> None:
        """Stop watching (the signal wake-up fd is restored).  Only for a watchdog that
        was never armed or is disarmed: once a stop has begun it guards the process until
        :meth:`disarm` says the clean-up completed (a node process: to its end)."""
        signal.set_wakeup_fd(self._previous_fd)
        self._write.close()
        self._read.close()


class StopSignals:
    """SIGINT and SIGTERM as a request to stop (:meth:`done`), checked by the spin loop.

    Shared by every node's main (:func:`run`; the recorder counts a second signal rather
    than raising, so its drain can skip the backlog) and the composed graph
    (:mod:`pneu_twin.composed`).

    :param name: the node's name; with it a :class:`StopWatchdog` guards the stop.
    :param signals: the signals that ask for a stop.
    :param second_raises: a second signal raises KeyboardInterrupt (stop now); else
        it is only counted (:attr:`count`).
    :param watchdog_on_signal: the watchdog's deadline starts at the first signal;
        else only at :meth:`cleanup_started` (a process that has work to finish after
        the signal, such as a composed graph whose recorder drains).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, name: str | None = None, signals: Sequence[int] = SIGNALS,
                 second_raises: bool = True, watchdog_on_signal: bool = True) -> None:
        self.signum: int | None = None
        self.at_ns: int | None = None     # wall-clock time of the first signal [ns]
        self.count = 0                    # stop signals received
        self._second_raises = second_raises
        self._previous = {s: signal.signal(s, self._handle) for s in signals}
        self._watchdog = None if name is None else StopWatchdog(
            name, signals=tuple(signals) if watchdog_on_signal else ())

    def _handle(self, signum: int, frame: Any) -> None:
        del frame
        self.count += 1
        if self.signum is not None:
            if self._second_raises:
                raise KeyboardInterrupt
            return
        self.signum = signum
        self.at_ns = time.time_ns()

    def done(self) -> bool:
        return self.signum is not None

    def cleanup_started(self) -> None:
        """The node is being destroyed: from now on a hang ends the process (watchdog)."""
        if self._watchdog is not None:
            self._watchdog.arm()

    def restore(self) -> None:
        """Put the previous handlers back.  An armed watchdog stays armed until the process
        ends (a hang may still come, e.g. in rclpy's exit handlers) or
        :meth:`cleanup_finished` disarms it; one that never was
        (the node did not start, or nothing stopped it) is closed."""
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        if self._watchdog is not None and not self._watchdog.armed:
            self._watchdog.close()
            self._watchdog = None


    def cleanup_finished(self) -> None:
        """The clean-up completed (nodes destroyed, ``try_shutdown`` and :meth:`restore`
        returned): the watchdog is disarmed and closed, so a process that goes on (a
        Python caller of :func:`pneu_twin.composed.run_composed`) is not ended 4 s later.
        A clean-up that hangs never gets here, and the armed watchdog still ends it."""
        if self._watchdog is not None:
            self._watchdog.disarm()
            self._watchdog.close()
            self._watchdog = None


class AnyDone:
    """Done when any of the given futures (anything with ``done()``) is."""

    def __init__(self, *things) -> None:
        self._things = [t for t in things if t is not None]

    def done(self) -> bool:
        return any(t.done() for t in self._things)


class StartupError(Exception):
    """A node cannot start with its parameters (printed as one line, exit status 1)."""


def init(args: Sequence[str] | None = None, name: str | None = None,
         second_raises: bool = True) -> StopSignals:
    """``rclpy.init`` without rclpy's signal handlers; returns this process's stop request.

    :param name: the node's name: arms a :class:`StopWatchdog` for its stop.
    :param second_raises: see :class:`StopSignals`.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    return StopSignals(name, second_raises=second_raises)


def run(name: str, make_node: Callable[[], Node], args: Sequence[str] | None = None, *,
        second_raises: bool = True,
        raise_startup_errors: bool = False) -> tuple[int, Node | None]:
    """Run one node in this process until it is done, a stop signal or shutdown.

    The ros2/examples (jazzy) main: ``rclpy.init``, build the node, spin, catch
    ``KeyboardInterrupt`` and ``ExternalShutdownException``, destroy the node,
    ``try_shutdown``; with :class:`StopSignals` for the signals and the node's
    optional parts:

    - ``node.guard`` (a :class:`~pneu_control.graph_guard.GraphGuard`): its ``failed``
      ends the spin, and a conflict gives :data:`~pneu_control.graph_guard.CONFLICT_EXIT`;
    - ``node.done`` (anything with ``done()``): the node's own end (the plant's duration);
    - ``node.end_run(executor, stop)``: after the spin, before the node is destroyed
      (the plant flushes its last states, the recorder takes its backlog);
    - ``node.last_words()``: a line printed to stderr before the node is destroyed,
      however the run ended (the plant's summary).

    :param second_raises: a second stop signal raises KeyboardInterrupt (else it is only
        counted: the recorder's drain looks at :attr:`StopSignals.count`).
    :param raise_startup_errors: a node that cannot start raises (for a caller that
        reports it itself) instead of being printed as ``<name>: error: ...``.
    :returns: (exit status, the node, or None when it failed to start).
    """
    stop = init(args, name, second_raises=second_raises)
    try:
        node = make_node()
    except BaseException as error:
        stop.restore()
        rclpy.try_shutdown()
        if raise_startup_errors or not isinstance(
                error, (InvalidParameterValueException, StartupError)):
            raise
        print(f'{name}: error: {error}', file=sys.stderr)
        return 1, None
    guard = getattr(node, 'guard', None)
    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    try:
        spin_executor(executor, node,
                      AnyDone(stop, getattr(node, 'done', None), guard and guard.failed))
        if hasattr(node, 'end_run'):
            node.end_run(executor, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if hasattr(node, 'last_words'):
            print(node.last_words(), file=sys.stderr, flush=True)
        stop.cleanup_started()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        stop.restore()
    return (CONFLICT_EXIT if guard is not None and guard.conflict else 0), node


def run_node(name: str, make_node: Callable[[], Node],
             args: Sequence[str] | None = None) -> int:
    """Every twin node's ``main()``: :func:`run`, returning the process exit status."""
    return run(name, make_node, args)[0]
