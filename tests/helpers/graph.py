"""Test-side helpers for the node-graph tests: run real node processes, record states.

Nothing is mocked: the nodes are the real modules in their own processes (started
by :mod:`pneu_twin.launcher`), the test process is one more DDS participant that
subscribes to the states (and, where a test says so, publishes bad input).
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from pneu_control.contract import state_topic
from pneu_control.qos import STATE_QOS
from pneu_control.stamps import stamp_ns
from pneu_interfaces.msg import CylinderState
from pneu_twin.graph_wiring import graph_for_params
from pneu_twin.launcher import Launcher
from pneu_twin.setpoint_client import LatchedSetpoint
from pneu_twin.model.params import load_params

# reader side: deep enough never to drop what the plant's writer delivers
RECORD_QOS = QoSProfile(depth=100_000, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=STATE_QOS.durability)
STATE_COLUMNS = {'a': (0, 1, 2, 3), 'b': (5, 6, 7, 8)}   # x, v, P1, P2 in simulate().states


@dataclass
class Recording:
    """States received per axis: stamp [ns] -> (x, v, P_cap, P_rod), and arrival times."""

    states: dict[str, dict[int, tuple]] = field(default_factory=lambda: {'a': {}, 'b': {}})
    arrivals: dict[str, list[tuple[int, float]]] = field(default_factory=lambda: {'a': [], 'b': []})

    def array(self, axis: str, n_steps: int, period_ns: int = 1_000_000) -> np.ndarray:
        """(n_steps + 1, 4) array of the states at stamps 0 .. n_steps periods."""
        got = self.states[axis]
        missing = [k for k in range(n_steps + 1) if k * period_ns not in got]
        assert not missing, f'axis {axis}: {len(missing)} states missing, first {missing[:5]}'
        return np.array([got[k * period_ns] for k in range(n_steps + 1)])


class StateRecorder:
    """A test-process node (own context) recording ``/pneu/{a,b}/state``."""

    def __init__(self, name: str = 'graph_test') -> None:
        self.context = Context()
        rclpy.init(context=self.context, args=[])
        self.node = Node(name, context=self.context, enable_rosout=False)
        self.recording = Recording()
        for axis in ('a', 'b'):
            self.node.create_subscription(CylinderState, state_topic(axis),
                                          lambda m, a=axis: self._on_state(a, m), RECORD_QOS)
        from rclpy.experimental import EventsExecutor
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_state(self, axis: str, msg: CylinderState) -> None:
        t_ns = stamp_ns(msg.header.stamp)
        self.recording.states[axis].setdefault(
            t_ns, (msg.position, msg.velocity, msg.pressure_cap, msg.pressure_rod))
        self.recording.arrivals[axis].append((t_ns, time.monotonic()))

    def spin_until(self, done: Callable[[], bool], timeout_s: float,
                   every: Callable[[], None] | None = None) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if done():
                return True
            self.executor.spin_once(timeout_sec=0.02)
            if every is not None:
                every()
        return done()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class PublicationTimes:
    """When the plant published each state of one axis, by its own clock.

    Every DDS sample carries the writer's source timestamp (the publishing process's
    system clock, the clock real-time plant stamps are taken from), so the plant's lag
    behind the wall clock is measured where it arises, whatever this process's own delay
    in reading (a starved test process reads late, not the plant).  No executor: the
    samples wait in the reader's history until :meth:`drain` takes them all at once
    (this rclpy's EventsExecutor hands no message info to callbacks, and a Python
    executor, one wait per sample, reads slower than 1 kHz on a loaded machine).
    """

    def __init__(self, axis: str, name: str = 'publication_times') -> None:
        self.context = Context()
        rclpy.init(context=self.context, args=[])
        self.node = Node(name, context=self.context, enable_rosout=False)
        self.samples: list[tuple[int, int]] = []    # (stamp [ns], source timestamp [ns])
        self._subscription = self.node.create_subscription(
            CylinderState, state_topic(axis), lambda _msg: None, RECORD_QOS)

    def drain(self, at_most: int = 2000) -> int:
        """Take the samples received so far (at most ``at_most``: a call never holds up its
        caller for long); returns the latest source timestamp [ns] (0 before the first)."""
        handle = self._subscription.handle
        with handle:
            for _ in range(at_most):
                taken = handle.take_message(CylinderState, False)
                if taken is None:
                    break
                msg, info = taken
                self.samples.append((stamp_ns(msg.header.stamp), int(info['source_timestamp'])))
        return self.samples[-1][1] if self.samples else 0

    def published_between(self, start_ns: int, end_ns: int) -> np.ndarray:
        """(n, 2) int64 array of (stamp, source timestamp) [ns] published in [start, end)."""
        rows = [s for s in self.samples if start_ns <= s[1] < end_ns]
        return np.array(rows, dtype=np.int64).reshape(-1, 2)

    def close(self) -> None:
        """Stop reading (the samples stay); a second call does nothing."""
        if self.context.ok():
            self.node.destroy_node()
            rclpy.try_shutdown(context=self.context)


@dataclass
class LockstepRun:
    recording: Recording
    plant_rc: int | None
    logs: dict[str, str]
    wall_s: float


def run_lockstep(duration_s: float, setpoint_m: float = 0.1, preset: str = 'paper',
                 during: Callable[[StateRecorder], Callable[[], None]] | None = None,
                 timeout_s: float = 90.0,
                 node_parameters: dict[str, dict[str, object]] | None = None) -> LockstepRun:
    """One lock-step scenario of the real graph with this process recording the states.

    :param during: given the recorder, returns a function called while spinning
        (e.g. to publish bad input).
    :param node_parameters: more parameters per node (e.g. ``check_graph: False`` for the
        nodes whose topics a test injects into, which would otherwise see a rival).
    """
    params = load_params(preset)
    # a state history as long as the run: this process is outside the handshake and,
    # on a loaded machine, may lag the plant by more than the default 1000 periods
    specs = graph_for_params(params, preset, sim_time=True, duration_s=duration_s,
                             wait_for_setpoint=True, extra_state_subscribers=1,
                             plant_parameters={'state_history_depth':
                                               int(round(duration_s * 1e3)) + 10},
                             node_parameters=node_parameters)
    recorder = StateRecorder()
    every = during(recorder) if during else None
    setpoint = None
    try:
        with Launcher(out=None) as launcher:
            launcher.start(specs)
            setpoint = LatchedSetpoint(setpoint_m, node_name='graph_test_setpoint')
            t0 = time.monotonic()
            plant = launcher['plant']
            recorder.spin_until(lambda: plant.returncode is not None or bool(launcher.died()),
                                timeout_s, every)
            wall = time.monotonic() - t0
            # drain what is still in flight
            n_final = int(round(duration_s * 1e3)) * 1_000_000
            recorder.spin_until(lambda: all(n_final in recorder.recording.states[a]
                                            for a in 'ab'), 3.0)
            launcher.stop()
            logs = {name: node.output() for name, node in launcher.nodes.items()}
            rc = plant.returncode
    finally:
        if setpoint is not None:
            setpoint.close()
        recorder.close()
    return LockstepRun(recorder.recording, rc, logs, wall)
