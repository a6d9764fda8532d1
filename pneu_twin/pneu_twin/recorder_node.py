"""The recorder node: the twin's topics, raw, into one MCAP file the way rosbag2 does.

``ros2 run pneu_twin recorder --ros-args -p output:=run.mcap`` (or ``pneu record -o
run.mcap``).  Thin: it subscribes, stamps, counts and queues the bytes; a thread
(:class:`~pneu_twin.bag.queued_writer.QueuedWriter`) writes them with
:class:`~pneu_twin.bag.BagWriter`, which knows the file format.

- Keeping up (the graph sends ~5,000 msg/s): raw taps (:mod:`pneu_twin.raw_taps`: the
  CDR bytes go to the file as received, never deserialized), emptied every
  :data:`TAKE_PERIOD_S` by a steady timer (up to :data:`TAKE_BATCH` per subscription
  and tick), each subscription's samples counted and queued as one batch
  (:mod:`pneu_twin.bag.take_ledger`), written by the writer thread (compression, file
  I/O) in batches too (:meth:`~pneu_twin.bag.BagWriter.write_batch`).  The writer
  thread shares the interpreter lock, so its cost is the graph's in a composed one.
  ``benchmarks/bench_recorder.py`` measures it, against the path before batching
  (``PNEU_RECORDER_PATH=baseline``: same bag, a Python step per message).
- ``log_time`` = the node clock when the message is taken (follows ``/clock`` when
  ``use_sim_time`` is set: read once per subscription and take, which is the value
  every per-message read would give), ``publish_time`` = the publisher's source
  timestamp, as rosbag2 records them.
- Losses are counted, per topic (:mod:`pneu_twin.bag.delivery`): gaps in each
  publisher's publication sequence numbers, and for the periodic streams (states,
  ``/clock``) the missing periods in the header stamps as a second, independent
  check.  Both are printed at the end; the sequence count is stored in the file as
  the ``pneu_twin.recording`` metadata record.  Several publishers on one topic at
  once (rclpy gives no publisher id) make that topic's count unknown, said so.
- QoS (:mod:`pneu_control.contract`): streams as the plant publishes them (reliable,
  10 s of history at 1 kHz, so a recorder briefly starved of CPU catches up); setpoint
  topics through the splitter's three subscriptions, so that every conventional
  publisher matches; a sample that arrives on more than one is recorded once.
- Stopping: SIGINT (Ctrl-C) and SIGTERM ask the node to stop; it first takes what
  DDS had already received by then (a recorder lagging a fast graph has a backlog in
  its reader history, which rclpy's default handlers would throw away with the
  context), then writes the file's summary and footer, so the file is complete.  A
  second signal skips the backlog.  Against SIGKILL the chunk in progress is flushed
  every ``flush_period_s`` (steady clock, 0.5 s by default), so a killed recording is
  readable up to its last flush.  A write that fails (disk full) stops the recording
  with one line and a non-zero status; the file stays readable up to its last chunk.

Parameters: :data:`PARAMETERS`.
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from datetime import datetime
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

from pneu_control.contract import (CLOCK_TYPE, CYLINDER_STATE_TYPE, STATE_QOS, TOPICS_BY_NAME,
                                   TWIN_TOPICS)
from pneu_control.node_parameters import declare
from pneu_control.parameters import ParamSpec, Range
from pneu_control.qos import SETPOINT_INPUT_QOS, profile
from pneu_control.runtime import StartupError, StopSignals, run
from pneu_twin.bag import BagWriter
from pneu_twin.bag.queued_writer import QueuedWriter
from pneu_twin.bag.recording_info import TopicLoss
from pneu_twin.bag.take_ledger import TakeLedger
from pneu_twin.bag.writer import COMPRESSIONS
from pneu_twin.raw_taps import drain, take_waiting, tap, taps_node
from pneu_twin.recording_meta import format_counts, offered_qos

TAKE_PERIOD_S = 0.01     # how often the taps are emptied [s, steady clock]
TAKE_BATCH = 1000        # samples per subscription and tick at most: every topic gets its turn
DEFAULT_FLUSH_PERIOD_S = 0.5
GRAPH_CHECK_PERIOD_S = 0.5   # how often publisher counts are looked at [s]
PERIODIC_TYPES = (CYLINDER_STATE_TYPE, CLOCK_TYPE)   # one sample per period: stamps checkable
# PNEU_RECORDER_PATH=baseline: the recorder as before issue 12's batching (a Python step
# per message, the mcap library's writer); for benchmarks/bench_recorder.py, same bag
BASELINE_ENV = 'PNEU_RECORDER_PATH'

PARAMETERS = (
    ParamSpec('output', str, '', 'file to create; empty: pneu_<date>_<time>.mcap'),
    ParamSpec('topics', list, [t.name for t in TWIN_TOPICS], 'twin topics to record'),
    ParamSpec('compression', str, 'zstd', 'chunk compression', choices=tuple(COMPRESSIONS)),
    ParamSpec('flush_period_s', float, DEFAULT_FLUSH_PERIOD_S, 'longest time between two '
              'flushed chunks [s, steady clock]: what a SIGKILL can lose',
              range=Range(0.0, None, low_open=True)),
    ParamSpec('overwrite', bool, False, 'replace the output file if it exists'),
)


def subscription_qos(latched: bool) -> tuple[QoSProfile, ...]:
    """The recorder's QoS profiles for a topic: one per subscription it makes (see the
    module docstring for why)."""
    if latched:     # the splitter's three, so the bag holds what the splitter could take
        return SETPOINT_INPUT_QOS
    return (profile(STATE_QOS),)    # reliable, volatile, the streams' depth


def default_output() -> str:
    return datetime.now().strftime('pneu_%Y%m%d_%H%M%S.mcap')


class Recorder(Node):
    """Records the twin's topics to one MCAP file (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('pneu_recorder', **kwargs)
        values = declare(self, PARAMETERS)
        output = values['output'] or default_output()
        topics = list(values['topics'])
        unknown = [t for t in topics if t not in TOPICS_BY_NAME]
        if unknown:
            raise StartupError(f'not twin topics: {", ".join(unknown)} '
                               f'(known: {", ".join(TOPICS_BY_NAME)})')
        self.topics: tuple[str, ...] = tuple(topics)
        self.ledger = TakeLedger(
            topics, dedup_topics=[t for t in topics if TOPICS_BY_NAME[t].latched],
            periodic_topics=[t for t in topics if TOPICS_BY_NAME[t].msgtype in PERIODIC_TYPES])
        self.delivery = self.ledger.delivery
        self.stamp_gaps = self.ledger.stamp_gaps
        self._registered: set[str] = set()
        self._clock = self.get_clock()
        self._baseline = os.environ.get(BASELINE_ENV) == 'baseline'
        self.writer = QueuedWriter(BagWriter(output, compression=values['compression'],
                                             overwrite=values['overwrite'],
                                             engine='mcap' if self._baseline else 'batch'),
                                   float(values['flush_period_s']))
        self._taps_node = taps_node(self, 'pneu_recorder_taps')
        self._taps = [(topic, sub) for topic in topics
                      for sub in tap(self._taps_node, topic,
                                     subscription_qos(TOPICS_BY_NAME[topic].latched))]
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._take_timer = self.create_timer(TAKE_PERIOD_S, self.take_all, clock=steady)
        self._graph_timer = self.create_timer(GRAPH_CHECK_PERIOD_S, self._check_publishers,
                                              clock=steady)
        self.done = _WriteFailed(self.writer)
        self.get_logger().info(f'recording {len(topics)} topics to {output}')

    @property
    def path(self):
        """The bag being written."""
        return self.writer.writer.path

    def take_all(self) -> None:
        """Take every sample waiting on the taps (each subscription up to TAKE_BATCH)."""
        if self._baseline:
            for topic, subscription in self._taps:
                for data, info in take_waiting(subscription, TAKE_BATCH):
                    self._take(topic, data, info)
            return
        sim_time = self._clock.ros_time_is_active
        for topic, subscription in self._taps:
            samples = take_waiting(subscription, TAKE_BATCH)
            if samples:
                self._take_batch(topic, samples, self._clock.now().nanoseconds
                                 if sim_time else None)

    def _take_batch(self, topic: str, samples: list, sim_now_ns: int | None) -> None:
        """The samples of one subscription, taken just now, as :meth:`_take` one by one.

        :param sim_now_ns: the node clock [ns] when it follows ``/clock``: one read,
            because a subscription callback sets that clock and none runs during this
            timer callback, so a read per message would return this value every time;
            None on the system clock, which the ledger then reads per message (rcl's
            ROS clock without an override reads ``CLOCK_REALTIME``, as ``time.time_ns``).
        """
        batch = self.ledger.batch(topic, samples, sim_now_ns)
        if batch is not None:
            self._register(topic)
            self.writer.write_batch(topic, *batch)

    def _register(self, topic: str) -> None:
        if topic not in self._registered:
            # Registered at the first message, when its publishers are known: rosbag2
            # records the QoS they offer.
            self._registered.add(topic)
            publishers = self.get_publishers_info_by_topic(topic)
            self.writer.add_topic(topic, [offered_qos(p.qos_profile) for p in publishers])

    def _take(self, topic: str, data: bytes, info: dict[str, int]) -> None:
        """One sample (the baseline path, :data:`BASELINE_ENV`)."""
        log_time_ns = self._clock.now().nanoseconds
        source_ns = self.ledger.one(topic, data, info, log_time_ns)
        if source_ns is not None:
            self._register(topic)
            self.writer.write(topic, data, log_time_ns, source_ns)

    def _check_publishers(self) -> None:
        """Several publishers at once on a topic make its sequence count unknown."""
        for topic, delivery in self.delivery.items():
            if not delivery.several_publishers and self.count_publishers(topic) > 1:
                delivery.several_publishers = True

    def losses(self) -> dict[str, TopicLoss]:
        """What was received and lost per topic, so far."""
        return {topic: self.delivery[topic].result() for topic in self.topics}

    def finish(self) -> dict[str, int]:
        """Write the queue, the loss record, the summary and footer; close the file.

        :returns: messages written per topic.
        """
        counts = self.writer.close(self.losses())
        return {topic: counts.get(topic, 0) for topic in self.topics}

    def conclude(self) -> tuple[str, dict[str, int], str]:
        """Close the file (if not yet) and say what it holds: the end of every recording,
        in its own process (:func:`record`) or in a composed graph.

        :returns: (file written, messages per topic, the per-topic report to print).
        :raises RecordingFailed: when a write failed; the file holds what was written
            before, readable up to its last complete chunk.
        """
        counts = self.finish()
        report = format_counts(counts, self.losses(),
                               {t: g.missing() for t, g in self.stamp_gaps.items()})
        error = self.writer.error
        if error is not None:
            raise RecordingFailed(
                f'writing {self.path} failed: {error.strerror or error} (errno {error.errno}); '
                f'the recording stopped there, and the file is readable up to its last '
                f'complete chunk ({self.writer.dropped} messages not written)')
        return str(self.path), counts, report

    def end_run(self, executor: Executor, stop: StopSignals) -> None:
        """After the spin (:func:`pneu_control.runtime.run`): take the backlog."""
        if self.writer.error is None:
            drain(self, executor, stop)

    def destroy_node(self) -> None:
        self.finish()
        self._taps_node.destroy_node()
        super().destroy_node()


class _WriteFailed:
    """Done when the bag writer failed (a full disk): the recording stops."""

    def __init__(self, writer: QueuedWriter) -> None:
        self._writer = writer

    def done(self) -> bool:
        return self._writer.error is not None


class RecordingFailed(Exception):
    """The recording could not start (a parameter refused) or writing the bag failed (a
    full disk); the message is one line for the user."""


def record(parameter_overrides: Sequence[Parameter] = (),
           args: Sequence[str] | None = None) -> tuple[str, dict[str, int], str]:
    """Run a recorder until SIGINT/SIGTERM, then take its backlog and close the file.

    The nodes' main (:func:`pneu_control.runtime.run`); stopping is a request, not an
    immediate shutdown: rclpy's own handlers shut the context down at the signal, and
    whatever DDS has received but the node has not yet taken would be lost with it (a
    recorder lagging a 1 kHz graph by a second would drop a second of every topic).  So
    the signal only ends the spin; the recorder then takes that backlog
    (:func:`drain`; a second signal ends it) and closes the file.

    :param parameter_overrides: the node's parameters (``output``, ``topics``, ...).
    :param args: command-line arguments for ``rclpy.init`` (``--ros-args ...``).
    :returns: (file written, messages per topic, the per-topic report to print).
    :raises RecordingFailed: a parameter refused, or a write failed; the file then holds
        what was written before, readable up to its last complete chunk.
    """
    def make() -> Recorder:
        node = Recorder(parameter_overrides=list(parameter_overrides))
        print(f'recording to {node.path} (Ctrl-C to stop)', flush=True)
        return node

    try:
        _status, node = run('recorder', make, args, second_raises=False, raise_startup_errors=True)
    except (InvalidParameterValueException, StartupError) as error:
        raise RecordingFailed(str(error)) from None
    return node.conclude()


def main(args: Sequence[str] | None = None) -> None:
    """``ros2 run pneu_twin recorder``: record until Ctrl-C, then print the counts."""
    import sys
    try:
        path, _counts, report = record(args=args)
    except RecordingFailed as error:
        print(f'recorder: error: {error}', file=sys.stderr, flush=True)
        sys.exit(1)
    print(f'wrote {path}\n{report}', flush=True)


if __name__ == '__main__':
    main()
