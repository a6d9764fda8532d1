"""When axis A's states and commands reached this process, by Fast DDS's own clock.

Each sample is taken with its DDS reception timestamp: the system time at which Fast
DDS's receive thread put it into this reader's history, so a gap in those times is a
gap in delivery, however late this process's Python takes the samples (beside two busy
loops it was seen starved for 2 s).  No executor: the samples wait in the readers'
histories until :meth:`ReceptionTimes.drain` takes them all.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from pneu_control.contract import state_topic, valve_topic
from pneu_interfaces.msg import CylinderState, ValveCommand

# deep enough never to drop what a writer delivers between two drains
READER_QOS = QoSProfile(depth=100_000, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE)


def shm_mappings(pid: int) -> int:
    """How many of process ``pid``'s memory mappings are Fast DDS shared-memory files
    (segments and ports under /dev/shm/fastrtps_*): 0 for a UDP-only participant."""
    maps = Path(f'/proc/{pid}/maps').read_text().splitlines()
    return sum('/dev/shm/fastrtps_' in line for line in maps)


class ReceptionTimes:
    """A reader (own context) of ``/pneu/a/state`` ('state') and ``/pneu/a/valve``
    ('valve'), keeping each sample's reception time [ns, system clock]."""

    def __init__(self, name: str) -> None:
        self.context = Context()
        rclpy.init(context=self.context, args=[])
        self.node = Node(name, context=self.context, enable_rosout=False)
        self.received: dict[str, list[int]] = {'state': [], 'valve': []}
        self._readers = {
            'state': (self.node.create_subscription(CylinderState, state_topic('a'),
                                                    lambda _m: None, READER_QOS), CylinderState),
            'valve': (self.node.create_subscription(ValveCommand, valve_topic('a'),
                                                    lambda _m: None, READER_QOS), ValveCommand)}

    def drain(self) -> None:
        """Take every sample received so far."""
        for kind, (subscription, msg_type) in self._readers.items():
            with subscription.handle:
                while (taken := subscription.handle.take_message(msg_type, False)) is not None:
                    self.received[kind].append(int(taken[1]['received_timestamp']))

    def count(self, kind: str) -> int:
        return len(self.received[kind])

    def spin_until(self, done: Callable[[], bool], timeout_s: float) -> bool:
        """Drain every 5 ms until ``done()`` or ``timeout_s`` [s] passed; ``done()``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.drain()
            if done():
                return True
            time.sleep(0.005)
        self.drain()
        return done()

    def longest_gap_s(self, kind: str, start_ns: int, end_ns: int) -> float:
        """The longest time [s] in (start, end] without a sample of ``kind``: from the last
        one before ``start``, between them, and from the last one to ``end`` (a stall
        still going at the end counts up to it)."""
        times = sorted(self.received[kind])
        before = [t for t in times if t <= start_ns]
        edges = [before[-1] if before else start_ns,
                 *(t for t in times if start_ns < t <= end_ns), end_ns]
        return max(b - a for a, b in zip(edges, edges[1:])) * 1e-9

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
