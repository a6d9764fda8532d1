"""Process supervision: start node processes, watch them, stop them in order.

What ``pneu launch``, ``pneu doe`` and the graph tests use on machines without ``ros2
launch``.  ROS-free: each process (a :class:`~pneu_twin.graph_wiring.NodeSpec`, whose
wiring lives in :mod:`pneu_twin.graph_wiring`, or any :class:`ProcessSpec`) is
``python -m pneu_twin.lifeline MODULE ARGS...`` in its own session, so a Ctrl-C in the
terminal reaches only the launcher, which then stops the children group by group:
SIGINT, wait, SIGTERM, then SIGUSR1 (print your stacks) and SIGKILL.
:mod:`pneu_twin.lifeline` ends a node whose launcher died without stopping it
(SIGKILL, SIGHUP): it watches a pipe whose write end only the launcher holds and, on
Linux, sets the parent-death signal.  Every output line of a child is shown prefixed
with ``[name]`` and kept for inspection.  The setpoint client is
:mod:`pneu_twin.setpoint_client`.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import IO, Protocol

from pneu_twin.dds import transport_env

GRACE_S = 5.0
KILL_WAIT_S = 2.0
STACK_DUMP_WAIT_S = 1.0   # for a stuck node's faulthandler output to reach its log


class ProcessSpec(Protocol):
    """What :class:`Launcher` starts: a named command line (a
    :class:`~pneu_twin.graph_wiring.NodeSpec`, a :class:`ModuleProcess`)."""

    name: str

    def argv(self, lifeline: bool = True) -> list[str]:
        """The command line; with ``lifeline`` run under :mod:`pneu_twin.lifeline`."""
        ...


@dataclass(frozen=True)
class ModuleProcess:
    """A Python module run as a supervised process (``python -m MODULE ARGS...``).

    :param name: log prefix and key in :attr:`Launcher.nodes`.
    :param module: the module run with ``python -m``.
    :param args: its arguments.
    """

    name: str
    module: str
    args: tuple[str, ...] = ()

    def argv(self, lifeline: bool = True) -> list[str]:
        wrapper = ['-m', 'pneu_twin.lifeline', self.module] if lifeline else ['-m', self.module]
        return [sys.executable, '-u', *wrapper, *self.args]


class NodeProcess:
    """A running node: its process and the lines it printed."""

    def __init__(self, spec: ProcessSpec, out: IO[str] | None, env: Mapping[str, str] | None,
                 lifeline_fd: int | None = None, prefix: bool = True,
                 stdin: bool = False) -> None:
        self.spec = spec
        self.name = spec.name
        self.lines: list[str] = []
        self.stop_requested = False
        self._out = out
        self._prefix = f'[{self.name}] ' if prefix else ''
        self._cond = threading.Condition()
        child_env = dict(env if env is not None else os.environ, RCUTILS_COLORIZED_OUTPUT='0')
        child_env.update(transport_env(child_env))   # PNEU_DDS_TRANSPORT: see pneu_twin.dds
        if lifeline_fd is not None:
            child_env.update(lifeline_env(lifeline_fd))
        self.proc = subprocess.Popen(
            spec.argv(lifeline=lifeline_fd is not None), stdout=subprocess.PIPE,
            stdin=subprocess.PIPE if stdin else None,
            stderr=subprocess.STDOUT, text=True, bufsize=1, env=child_env,
            start_new_session=True, pass_fds=() if lifeline_fd is None else (lifeline_fd,))
        self._reader = threading.Thread(target=self._pump, name=f'log-{self.name}', daemon=True)
        self._reader.start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            line = line.rstrip('\n')
            with self._cond:
                self.lines.append(line)
                self._cond.notify_all()
            if self._out is not None:
                try:
                    print(f'{self._prefix}{line}', file=self._out, flush=True)
                except ValueError:   # output closed at interpreter exit
                    pass
        with self._cond:
            self._cond.notify_all()

    @property
    def returncode(self) -> int | None:
        return self.proc.poll()

    def send(self, line: str) -> bool:
        """Write one line to the process's standard input (a :class:`Launcher` with
        ``stdin=True``); False when the process no longer reads it."""
        assert self.proc.stdin is not None, 'started without stdin=True'
        try:
            self.proc.stdin.write(line.rstrip('\n') + '\n')
            self.proc.stdin.flush()
            return True
        except (BrokenPipeError, ValueError):
            return False

    def output(self) -> str:
        with self._cond:
            return '\n'.join(self.lines)

    def wait_for_line(self, text: str, timeout_s: float) -> bool:
        """Block until a line containing ``text`` was printed (True) or timeout/exit (False)."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            seen = 0
            while True:
                for line in self.lines[seen:]:
                    if text in line:
                        return True
                seen = len(self.lines)
                left = deadline - time.monotonic()
                if left <= 0 or (self.proc.poll() is not None and not self._reader.is_alive()):
                    return False
                self._cond.wait(min(left, 0.1))

    def signal(self, signum: int) -> None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signum)
            except ProcessLookupError:
                pass

    def join_output(self, timeout_s: float = 2.0) -> None:
        self._reader.join(timeout_s)


def lifeline_env(read_fd: int) -> dict[str, str]:
    """Environment for :mod:`pneu_twin.lifeline` in a child started from this thread."""
    from pneu_twin import lifeline
    env = {lifeline.FD_ENV: str(read_fd), lifeline.PID_ENV: str(os.getpid())}
    # the kernel's parent-death signal follows the thread that forks: only the main
    # thread lives as long as the launcher
    if threading.current_thread() is threading.main_thread():
        env[lifeline.PDEATHSIG_ENV] = '1'
    return env


class Launcher:
    """Starts :class:`ProcessSpec` processes and stops them in order.

    The nodes also end when this process ends without stopping them (see
    :mod:`pneu_twin.lifeline`): they watch a pipe only this process writes.

    :param out: where log lines go (None: kept only, e.g. in tests).
    :param env: environment of the children (default: this process's).
    :param prefix: prefix each line shown with ``[name]`` (off for a child that
        prefixes its own lines, such as a whole graph in one process).
    :param stdin: give each child a pipe as standard input (:meth:`NodeProcess.send`),
        for a child that takes requests (:mod:`pneu_twin.graph_worker`).
    """

    def __init__(self, out: IO[str] | None = sys.stdout, env: Mapping[str, str] | None = None,
                 prefix: bool = True, stdin: bool = False) -> None:
        self.out = out
        self.env = env
        self.prefix = prefix
        self.stdin = stdin
        self.nodes: dict[str, NodeProcess] = {}
        self._lifeline: tuple[int, int] | None = None   # (read, write) ends of the pipe

    def __enter__(self) -> Launcher:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self, specs: Iterable[ProcessSpec]) -> None:
        """Start ``specs``, each in a session of its own, under the lifeline."""
        if self._lifeline is None:
            self._lifeline = os.pipe()     # both ends close-on-exec; the read end is passed
        for spec in specs:
            self.nodes[spec.name] = NodeProcess(spec, self.out, self.env, self._lifeline[0],
                                                self.prefix, self.stdin)

    def __getitem__(self, name: str) -> NodeProcess:
        return self.nodes[name]

    def died(self) -> list[NodeProcess]:
        """Nodes that ended although nobody asked them to."""
        return [n for n in self.nodes.values() if n.returncode is not None and not n.stop_requested]

    def wait(self, until: str | None = None, timeout_s: float | None = None) -> str:
        """Wait until node ``until`` exits ('done'), another node dies ('died'), or timeout.

        :returns: 'done', 'died' or 'timeout'.
        """
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            if until is not None and self.nodes[until].returncode is not None:
                return 'done'
            if any(n.name != until for n in self.died()):
                return 'died'
            if deadline is not None and time.monotonic() >= deadline:
                return 'timeout'
            time.sleep(0.05)

    def stop(self, grace_s: float = GRACE_S,
             order: Sequence[Collection[str]] | None = None) -> dict[str, int]:
        """Stop every running node, group by group in ``order``: SIGINT, wait ``grace_s``,
        SIGTERM, wait, then SIGUSR1 (stacks to the log) and SIGKILL for the stragglers.

        :param grace_s: how long a group has to stop after SIGINT [s].
        :param order: groups of node names, stopped one after the other (a group's
            next starts when the one before has ended); nodes in no group stop
            with the first.  None: all at once.
        :returns: exit status per node.
        """
        groups = [list(group) for group in (order or [])] or [[]]
        named = {name for group in groups for name in group}
        groups[0] = groups[0] + [name for name in self.nodes if name not in named]
        for group in groups:
            self._stop_group([self.nodes[name] for name in group if name in self.nodes], grace_s)
        for node in self.nodes.values():
            node.join_output()
        if self._lifeline is not None:
            for fd in self._lifeline:
                os.close(fd)
            self._lifeline = None
        return {n.name: n.returncode for n in self.nodes.values()}

    def _stop_group(self, nodes: list[NodeProcess], grace_s: float) -> None:
        running = [n for n in nodes if n.returncode is None]
        for node in running:
            node.stop_requested = True
            node.signal(signal.SIGINT)
        for sig, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGKILL, KILL_WAIT_S)):
            deadline = time.monotonic() + wait_s
            while any(n.returncode is None for n in running) and time.monotonic() < deadline:
                time.sleep(0.02)
            stragglers = [n for n in running if n.returncode is None]
            if sig == signal.SIGKILL and stragglers:
                self._dump_stacks(stragglers)
                stragglers = [n for n in stragglers if n.returncode is None]
            for node in stragglers:
                self._say(f'{node.name} did not stop; sending {sig.name}')
                node.signal(sig)
        for node in running:
            try:
                node.proc.wait(KILL_WAIT_S)
            except subprocess.TimeoutExpired:
                pass

    def _dump_stacks(self, nodes: list[NodeProcess]) -> None:
        """Have stuck nodes print their threads' stacks (into their logs) before SIGKILL."""
        from pneu_twin.lifeline import STACK_DUMP_SIGNAL
        for node in nodes:
            self._say(f'{node.name} did not stop; its stacks follow')
            node.signal(STACK_DUMP_SIGNAL)
        deadline = time.monotonic() + STACK_DUMP_WAIT_S
        while time.monotonic() < deadline and any(n.returncode is None for n in nodes):
            time.sleep(0.05)

    def _say(self, text: str) -> None:
        if self.out is not None:
            print(f'[launch] {text}', file=self.out, flush=True)
