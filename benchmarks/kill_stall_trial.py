"""One trial of ``bench_kill_stall.py``: start the real-time graph, SIGKILL one node, and
measure from this process how long the rest of the graph stops being delivered.

This process is one more DDS participant (a reader of A's states and A's valve
commands), apart from the graph's processes.  Its samples are taken without an
executor, with their DDS timestamps: the source timestamp (when the plant, or A,
published: the writer's system clock) and the reception timestamp (when Fast DDS put
the sample into this reader's history, in its own receive thread), so a gap in the
reception times is a delivery gap, not this process's Python loop being late, and a
gap in the source times is the writer not publishing.  All times are system-clock
nanoseconds, the clock ROS log stamps use too.
"""
from __future__ import annotations

import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

SETTLE_S = 1.5        # healthy running before the kill: the baseline window [s]
START_TIMEOUT_S = 60.0


@dataclass
class Samples:
    """(stamp, source, received) [ns] of one topic as this reader took them."""

    rows: list[tuple[int, int, int]] = field(default_factory=list)

    def column(self, k: int) -> list[int]:
        return sorted(r[k] for r in self.rows)


def max_gap_s(times_ns: list[int], start_ns: int, end_ns: int) -> float:
    """The longest time without a sample in (start, end] [s]: between the last sample
    at or before ``start`` (or ``start``) and the next, between samples, and from the
    last one to ``end`` (a stall still going at the end counts up to there)."""
    before = [t for t in times_ns if t <= start_ns]
    inside = [t for t in times_ns if start_ns < t <= end_ns]
    edges = [before[-1] if before else start_ns, *inside, end_ns]
    return max(b - a for a, b in zip(edges, edges[1:])) * 1e-9


@dataclass
class TrialResult:
    """Figures of one trial [s] (gaps) and the plant's verdicts."""

    victim: str
    transport: str
    gap_rx_a_s: float          # A's states: longest reception gap after the kill
    gap_src_a_s: float         # A's states: longest gap in the plant's publication times
    gap_valve_a_s: float       # A's commands: longest reception gap after the kill
    base_rx_a_s: float         # the same reception gap in the SETTLE_S before the kill
    base_valve_a_s: float
    a_timed_out_s: float | None    # first 'valve a: last command' after the kill, from it
    late_lines: list[str]      # the plant's 'periods late' lines after the kill
    late_before: int           # ... and their number in the SETTLE_S before it
    shm_maps: int              # /dev/shm/fastrtps_* mappings of the plant process

    def line(self) -> str:
        timed = 'no' if self.a_timed_out_s is None else f'at +{self.a_timed_out_s:.3f} s'
        return (f'kill {self.victim} ({self.transport}): A states gap rx {self.gap_rx_a_s:.3f} s '
                f'(src {self.gap_src_a_s:.3f}, before kill {self.base_rx_a_s:.3f}), A commands '
                f'gap {self.gap_valve_a_s:.3f} s (before {self.base_valve_a_s:.3f}), valve A '
                f'timed out: {timed}, plant late lines after kill {len(self.late_lines)} '
                f'(before {self.late_before}), '
                f'plant SHM mappings {self.shm_maps}')


def log_stamp_ns(line: str) -> int | None:
    """The system-clock stamp [ns] of a ROS log line ``[SEVERITY] [s.ns] [node]: ...``."""
    found = re.search(r'\[(\d+)\.(\d{9})\]', line)
    return None if found is None else int(found.group(1)) * 1_000_000_000 + int(found.group(2))


def shm_mappings(pid: int) -> int:
    """How many of a process's memory mappings are Fast DDS shared-memory files."""
    try:
        return sum('/dev/shm/fastrtps_' in line for line in Path(f'/proc/{pid}/maps').read_text()
                   .splitlines())
    except OSError:
        return -1


class AxisReader:
    """This process's reader of A's states and A's valve commands (own context)."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.node import Node
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        from pneu_control.contract import state_topic, valve_topic
        from pneu_interfaces.msg import CylinderState, ValveCommand
        self.context = Context()
        rclpy.init(context=self.context, args=[])
        self.node = Node('kill_stall_reader', context=self.context, enable_rosout=False)
        qos = QoSProfile(depth=100_000, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
        self.states, self.commands = Samples(), Samples()
        self._subs = [(self.node.create_subscription(CylinderState, state_topic('a'),
                                                     lambda _m: None, qos), CylinderState,
                       self.states),
                      (self.node.create_subscription(ValveCommand, valve_topic('a'),
                                                     lambda _m: None, qos), ValveCommand,
                       self.commands)]

    def drain(self) -> None:
        from pneu_control.stamps import stamp_ns
        for sub, msg_type, out in self._subs:
            with sub.handle:
                while (taken := sub.handle.take_message(msg_type, False)) is not None:
                    msg, info = taken
                    out.rows.append((stamp_ns(msg.header.stamp), int(info['source_timestamp']),
                                     int(info['received_timestamp'])))

    def spin(self, seconds: float, until=None) -> bool:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.drain()
            if until is not None and until():
                return True
            time.sleep(0.005)
        return until is None

    def close(self) -> None:
        import rclpy
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def run_trial(victim: str, window_s: float, out_dir: Path, transport: str,
              timeout_s: float = 1.0) -> TrialResult:
    """Start the real-time graph (plus a recorder when ``victim`` is the recorder), wait
    until both valves are commanded, SIGKILL ``victim`` and read ``window_s`` more.

    :param victim: node name: controller_b, controller_a, splitter or recorder; 'none'
        for the control (nothing killed, the same windows).
    :param window_s: how long to watch after the kill [s].
    :param out_dir: where the recorder's bag goes.
    :param transport: the graph's ``PNEU_DDS_TRANSPORT`` (udp, shm; see
        :mod:`pneu_twin.dds`); this reader keeps this process's environment's.
    :param timeout_s: the plant's command timeout [s].
    """
    import signal

    from pneu_twin.graph_wiring import graph_for_params
    from pneu_twin.launcher import Launcher
    from pneu_twin.model.params import load_params
    from pneu_twin.setpoint_client import LatchedSetpoint
    record = str(out_dir / f'kill-{os.getpid()}-{time.time_ns()}.mcap') \
        if victim == 'recorder' else None
    specs = graph_for_params(load_params('paper'), 'paper', sim_time=False, record=record,
                             plant_parameters={'command_timeout_s': timeout_s})
    reader = AxisReader()
    setpoint = None
    try:
        with Launcher(out=None, env=dict(os.environ, PNEU_DDS_TRANSPORT=transport)) as launcher:
            launcher.start(specs)
            setpoint = LatchedSetpoint(0.1, node_name='kill_stall_setpoint')
            plant = launcher['plant']
            ready = reader.spin(START_TIMEOUT_S, lambda: (
                plant.wait_for_line('valve a: commands arriving', 0) and
                plant.wait_for_line('valve b: commands arriving', 0) and
                len(reader.states.rows) > 0 and len(reader.commands.rows) > 0))
            if not ready:
                raise RuntimeError('the graph did not start:\n' + plant.output()[-3000:])
            reader.spin(SETTLE_S)
            shm = shm_mappings(plant.proc.pid)
            kill_ns = time.time_ns()
            if victim != 'none':    # 'none': the control, the same window without a kill
                launcher[victim].signal(signal.SIGKILL)
            reader.spin(window_s)
            end_ns = time.time_ns()
            lines = list(plant.lines)
    finally:
        if setpoint is not None:
            setpoint.close()
        reader.close()
    stamped = [(log_stamp_ns(l), l) for l in lines]
    after = [(t, l) for t, l in stamped if t is not None and t > kill_ns]
    before = [l for t, l in stamped if t is not None and 'periods late' in l and
              kill_ns - SETTLE_S * 1e9 < t <= kill_ns]
    timed = [t for t, l in after if 'valve a: last command' in l]
    rx = reader.states.column(2)
    return TrialResult(
        victim, transport, max_gap_s(rx, kill_ns, end_ns),
        max_gap_s(reader.states.column(1), kill_ns, end_ns),
        max_gap_s(reader.commands.column(2), kill_ns, end_ns),
        max_gap_s(rx, kill_ns - int(SETTLE_S * 1e9), kill_ns),
        max_gap_s(reader.commands.column(2), kill_ns - int(SETTLE_S * 1e9), kill_ns),
        None if not timed else (timed[0] - kill_ns) * 1e-9,
        [l for _, l in after if 'periods late' in l], len(before), shm)
