"""Start the twin's nodes as separate processes, show their logs, stop them cleanly.

What ``pneu launch`` (and the graph tests) use on machines without ``ros2 launch``.
The process handling is ROS-free: each node is ``python -m pneu_twin.lifeline
<package>.<module> --ros-args ...`` in its own session (so a Ctrl-C in the terminal
reaches only the launcher, which then stops the children in order: SIGINT, wait,
SIGTERM, SIGKILL).  :mod:`pneu_twin.lifeline` ends a node whose launcher died without
stopping it (SIGKILL, SIGHUP): it watches a pipe whose write end only the launcher
holds and, on Linux, sets the parent-death signal.
Every output line of a child is shown prefixed with ``[name]`` and kept for
inspection.  The setpoint client lives in :mod:`pneu_twin.setpoint_client`
(re-exported here as :class:`LatchedSetpoint`).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import IO

from pneu_twin.setpoint_client import LatchedSetpoint  # noqa: F401  (re-export)

GRACE_S = 5.0
KILL_WAIT_S = 2.0
STACK_DUMP_WAIT_S = 1.0   # for a stuck node's faulthandler output to reach its log


@dataclass(frozen=True)
class NodeSpec:
    """One node process.

    :param name: log prefix and ROS node name.
    :param module: the node module, run with ``python -m``.
    :param parameters: ROS parameters (``-p name:=value``).
    """

    name: str
    module: str
    parameters: Mapping[str, object] = field(default_factory=dict)

    def argv(self, lifeline: bool = True) -> list[str]:
        """The command line; with ``lifeline`` run under :mod:`pneu_twin.lifeline`."""
        wrapper = ['-m', 'pneu_twin.lifeline', self.module] if lifeline else ['-m', self.module]
        return [sys.executable, '-u', *wrapper, *self.ros_args()]

    def ros_args(self) -> list[str]:
        """``--ros-args -r __node:=NAME -p k:=v ...``: the node's name and parameters, for
        a process's command line or a composed node's ``cli_args`` (parsed alike by rcl)."""
        args = ['--ros-args', '-r', f'__node:={self.name}']
        for key, value in self.parameters.items():
            args += ['-p', f'{key}:={ros_value(value)}']
        return args


def ros_value(value: object) -> str:
    """A Python value as a ``-p name:=value`` literal (YAML, as rcl parses it)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        text = repr(value)
        return text if any(c in text for c in '.eEn') else text + '.0'
    return str(value)


def graph(preset: str, ratio_a: float, stroke_a_m: float, stroke_b_m: float, gain_v_per_m: float,
          *, sim_time: bool, duration_s: float = 0.0, wait_for_setpoint: bool = False,
          extra_state_subscribers: int = 0, record: str | None = None,
          plant_parameters: Mapping[str, object] | None = None,
          node_parameters: Mapping[str, Mapping[str, object]] | None = None) -> list[NodeSpec]:
    """The node processes of the twin: plant, two controllers, splitter (and recorder).

    :param sim_time: lock-step sim time (the plant owns ``/clock``) instead of real time.
    :param wait_for_setpoint: controllers stay silent until they have a setpoint, so a
        lock-step plant does not pass step 0 before the scenario's setpoint is in place.
    :param extra_state_subscribers: state subscribers beyond the controllers that a
        lock-step plant waits for before step 0 (a recorder, a test).
    :param record: MCAP output of a recorder node, or None for no recorder.
    :param node_parameters: more parameters per node name (``{'controller_a':
        {'check_graph': False}}``), applied last.
    """
    plant = {'preset': preset, 'mode': 'lockstep' if sim_time else 'realtime',
             'duration_s': float(duration_s),
             'wait_for_subscribers': 1 + extra_state_subscribers + (1 if record else 0)}
    plant.update(plant_parameters or {})
    specs = [NodeSpec('plant', 'pneu_twin.plant_node', plant)]
    for axis in ('a', 'b'):
        specs.append(NodeSpec(f'controller_{axis}', 'pneu_control.controller_node',
                              {'axis': axis, 'gain_v_per_m': float(gain_v_per_m),
                               'wait_for_setpoint': bool(wait_for_setpoint)}))
    specs.append(NodeSpec('splitter', 'pneu_control.splitter_node',
                          {'ratio_a': float(ratio_a), 'stroke_a_m': float(stroke_a_m),
                           'stroke_b_m': float(stroke_b_m)}))
    if record:
        specs.append(NodeSpec('recorder', 'pneu_twin.recorder_node',
                              {'output': record, 'use_sim_time': bool(sim_time)}))
    extra = node_parameters or {}
    unknown = set(extra) - {spec.name for spec in specs}
    if unknown:
        raise ValueError(f'node_parameters: no node named {", ".join(sorted(unknown))}')
    return [NodeSpec(s.name, s.module, {**s.parameters, **extra.get(s.name, {})}) for s in specs]


def graph_for_params(params, preset: str, **kwargs) -> list[NodeSpec]:
    """:func:`graph` with the split, strokes and gain of a loaded ``PlantParams``."""
    return graph(preset, params.control.split_ratio_a, params.cylinder_a.stroke_m,
                 params.cylinder_b.stroke_m, params.control.gain_v_per_m, **kwargs)


class NodeProcess:
    """A running node: its process and the lines it printed."""

    def __init__(self, spec: NodeSpec, out: IO[str] | None, env: Mapping[str, str] | None,
                 lifeline_fd: int | None = None) -> None:
        self.spec = spec
        self.name = spec.name
        self.lines: list[str] = []
        self.stop_requested = False
        self._out = out
        self._cond = threading.Condition()
        child_env = dict(env if env is not None else os.environ, RCUTILS_COLORIZED_OUTPUT='0')
        if lifeline_fd is not None:
            child_env.update(lifeline_env(lifeline_fd))
        self.proc = subprocess.Popen(
            spec.argv(lifeline=lifeline_fd is not None), stdout=subprocess.PIPE,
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
                    print(f'[{self.name}] {line}', file=self._out, flush=True)
                except ValueError:   # output closed at interpreter exit
                    pass
        with self._cond:
            self._cond.notify_all()

    @property
    def returncode(self) -> int | None:
        return self.proc.poll()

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
    """Starts :class:`NodeSpec` processes and stops them in order.

    The nodes also end when this process ends without stopping them (see
    :mod:`pneu_twin.lifeline`): they watch a pipe only this process writes.

    :param out: where prefixed log lines go (None: kept only, e.g. in tests).
    :param env: environment of the children (default: this process's).
    """

    def __init__(self, out: IO[str] | None = sys.stdout, env: Mapping[str, str] | None = None) -> None:
        self.out = out
        self.env = env
        self.nodes: dict[str, NodeProcess] = {}
        self._lifeline: tuple[int, int] | None = None   # (read, write) ends of the pipe

    def __enter__(self) -> Launcher:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self, specs: Iterable[NodeSpec]) -> None:
        if self._lifeline is None:
            self._lifeline = os.pipe()     # both ends close-on-exec; the read end is passed
        for spec in specs:
            self.nodes[spec.name] = NodeProcess(spec, self.out, self.env, self._lifeline[0])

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

    def stop(self, grace_s: float = GRACE_S) -> dict[str, int]:
        """SIGINT every running node, wait, then SIGTERM and SIGKILL the stragglers.

        :returns: exit status per node.
        """
        running = [n for n in self.nodes.values() if n.returncode is None]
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
        for node in self.nodes.values():
            node.join_output()
        if self._lifeline is not None:
            for fd in self._lifeline:
                os.close(fd)
            self._lifeline = None
        return {n.name: n.returncode for n in self.nodes.values()}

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
