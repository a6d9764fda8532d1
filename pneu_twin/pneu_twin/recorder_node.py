"""The recorder node: the twin's topics, raw, into one MCAP file the way rosbag2 does.

``ros2 run pneu_twin recorder --ros-args -p output:=run.mcap`` (or ``pneu record -o
run.mcap``).  Thin: it subscribes, stamps, counts and queues the bytes; a thread
(:class:`~pneu_twin.bag.queued_writer.QueuedWriter`) writes them with
:class:`~pneu_twin.bag.BagWriter`, which knows the file format.

- Keeping up (the graph sends ~5,000 msg/s): raw subscriptions (``raw=True``: the
  CDR bytes go to the file as received, never deserialized), and each callback takes
  every sample already waiting on its subscription (``take_message`` in a loop, up to
  :data:`TAKE_BATCH`) instead of one per executor round: the SingleThreadedExecutor
  rebuilds its wait set for every callback, which alone capped a recorder at about
  1,300 msg/s on a loaded core.  Writing (compression, file I/O) is the writer
  thread's, so the executor only queues.  ``benchmarks/bench_recorder.py`` measures it.
- ``log_time`` = the node clock when the message is taken (follows ``/clock`` when
  ``use_sim_time`` is set), ``publish_time`` = the publisher's source timestamp, as
  rosbag2 records them.
- Losses are counted, per topic (:mod:`pneu_twin.bag.delivery`): gaps in each
  publisher's publication sequence numbers, and for the periodic streams (states,
  ``/clock``) the missing periods in the header stamps as a second, independent
  check.  Both are printed at the end; the sequence count is stored in the file as
  the ``pneu_twin.recording`` metadata record.  Several publishers on one topic at
  once (rclpy gives no publisher id) make that topic's count unknown, said so.
- QoS: streams reliable with a keep-last history of 10 000 samples (10 s at 1 kHz,
  so a recorder briefly starved of CPU catches up).  Setpoint topics are subscribed
  three times so that every conventional publisher matches: reliable +
  transient_local depth 1 (latched publishers such as ``pneu setpoint``, and the
  current setpoint for a late recorder), reliable + volatile depth 10 (ROS's default
  profile) and best effort + volatile depth 10 (the sensor-data profile); a sample
  that arrives on more than one of them is recorded once.
- Stopping: SIGINT (Ctrl-C) and SIGTERM ask the node to stop; it first takes what
  DDS had already received by then (a recorder lagging a fast graph has a backlog in
  its reader history, which rclpy's default handlers would throw away with the
  context), then writes the file's summary and footer, so the file is complete.  A
  second signal skips the backlog.  Against SIGKILL the chunk in progress is flushed
  every ``flush_period_s`` (steady clock, 0.5 s by default), so a killed recording is
  readable up to its last flush.  A write that fails (disk full) stops the recording
  with one line and a non-zero status; the file stays readable up to its last chunk.
"""
from __future__ import annotations

import functools
import importlib
import time
from collections.abc import Sequence
from datetime import datetime
from typing import Any

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from pneu_control.qos import SETPOINT_INPUT_QOS
from pneu_control.runtime import StopSignals
from pneu_control.contract import TOPICS_BY_NAME, TWIN_TOPICS
from pneu_twin.bag import BagWriter, OfferedQos
from pneu_twin.bag.cdr import CLOCK, CYLINDER_STATE
from pneu_twin.bag.delivery import StampGaps, TopicDelivery
from pneu_twin.bag.queued_writer import QueuedWriter
from pneu_twin.bag.recording_info import TopicLoss

STREAM_DEPTH = 10_000
TAKE_BATCH = 1000        # samples taken per callback at most, so every topic gets its turn
DEFAULT_FLUSH_PERIOD_S = 0.5
GRAPH_CHECK_PERIOD_S = 0.5   # how often publisher counts are looked at [s]
SPIN_PERIOD_S = 0.1      # longest wait before a stop request is noticed [s]
DRAIN_QUIET_S = 0.2      # no message for this long: the backlog is taken [s]
DRAIN_LATE_S = 0.2       # received this long after the stop: past the backlog [s]
DRAIN_MAX_S = 30.0       # never drain longer than this [s]
PERIODIC_TYPES = (CYLINDER_STATE, CLOCK)   # one sample per period: stamps checkable


def message_class(msgtype: str) -> type:
    """The generated Python class of ``pkg/msg/Type``."""
    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def subscription_qos(latched: bool) -> tuple[QoSProfile, ...]:
    """The recorder's QoS profiles for a topic: one per subscription it makes (see the
    module docstring for why)."""
    if latched:     # the splitter's three, so the bag holds what the splitter could take
        return SETPOINT_INPUT_QOS
    return (QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE),)


def offered_qos(profile: QoSProfile) -> OfferedQos:
    """A publisher's QoS (from graph introspection) as the bag metadata records it."""
    return OfferedQos(
        history=profile.history.name.lower(), depth=int(profile.depth),
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline_ns=profile.deadline.nanoseconds, lifespan_ns=profile.lifespan.nanoseconds,
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration_ns=profile.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def default_output() -> str:
    return datetime.now().strftime('pneu_%Y%m%d_%H%M%S.mcap')


def _stamp_ns(data: bytes) -> int:
    """``header.stamp`` (or ``Clock.clock``) of a raw message: the first 8 bytes after
    the CDR encapsulation header, little- or big-endian as it says."""
    order = 'little' if data[1] & 1 else 'big'
    sec = int.from_bytes(data[4:8], order, signed=True)
    return sec * 1_000_000_000 + int.from_bytes(data[8:12], order)


class Recorder(Node):
    """Records the twin's topics to one MCAP file.

    Parameters: ``output`` (file to create; default ``pneu_<date>_<time>.mcap``),
    ``topics`` (default: every twin topic), ``compression`` (``zstd``, ``lz4``,
    ``none``), ``flush_period_s`` (SIGKILL safety, [s]), ``overwrite`` (bool).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('pneu_recorder', **kwargs)
        output = self.declare_parameter('output', '').value or default_output()
        topics = list(self.declare_parameter('topics', [t.name for t in TWIN_TOPICS]).value)
        compression = self.declare_parameter('compression', 'zstd').value
        flush_period_s = float(self.declare_parameter('flush_period_s',
                                                      DEFAULT_FLUSH_PERIOD_S).value)
        overwrite = bool(self.declare_parameter('overwrite', False).value)
        unknown = [t for t in topics if t not in TOPICS_BY_NAME]
        if unknown:
            raise ValueError(f'not twin topics: {", ".join(unknown)} '
                             f'(known: {", ".join(TOPICS_BY_NAME)})')
        self.topics: tuple[str, ...] = tuple(topics)
        self.delivery = {t: TopicDelivery(dedup=TOPICS_BY_NAME[t].latched) for t in topics}
        self.stamp_gaps = {t: StampGaps() for t in topics
                           if TOPICS_BY_NAME[t].msgtype in PERIODIC_TYPES}
        self.taken = 0                 # messages taken from DDS so far
        self.last_received_ns = 0      # DDS receive time of the last one [ns, wall clock]
        self._registered: set[str] = set()
        self._clock = self.get_clock()
        self.writer = QueuedWriter(BagWriter(output, compression=compression,
                                             overwrite=overwrite), flush_period_s)
        self._topic_subscriptions = [sub for topic in topics for sub in self._subscribe(topic)]
        self._graph_timer = self.create_timer(GRAPH_CHECK_PERIOD_S, self._check_publishers)
        self.get_logger().info(f'recording {len(topics)} topics to {output}')

    @property
    def path(self):
        return self.writer.writer.path

    def _subscribe(self, topic: str) -> list:
        twin = TOPICS_BY_NAME[topic]
        profiles = subscription_qos(twin.latched)
        # With several subscriptions a publisher matches only some of them: that is the
        # point, so rclpy's "incompatible QoS" warning is not shown for these.
        quiet = SubscriptionEventCallbacks(incompatible_qos=lambda _event: None) \
            if len(profiles) > 1 else None
        subscriptions = []
        for profile in profiles:
            box: list = []
            callback = functools.partial(self._on_message, topic, box)
            sub = self.create_subscription(message_class(twin.msgtype), topic, callback,
                                           profile, raw=True, event_callbacks=quiet)
            box.append(sub)
            subscriptions.append(sub)
        return subscriptions

    def _on_message(self, topic: str, box: list, data: bytes, info: dict[str, int]) -> None:
        """Take this sample and every one already waiting on the same subscription."""
        self._take(topic, data, info)
        subscription = box[0]
        handle = subscription.handle
        with handle:
            for _ in range(TAKE_BATCH):
                taken = handle.take_message(subscription.msg_type, True)
                if taken is None:
                    break
                self._take(topic, *taken)

    def _take(self, topic: str, data: bytes, info: dict[str, int]) -> None:
        log_time_ns = self._clock.now().nanoseconds
        source_ns = info.get('source_timestamp', log_time_ns)
        self.taken += 1
        self.last_received_ns = info.get('received_timestamp') or time.time_ns()
        if not self.delivery[topic].accept(info.get('publication_sequence_number', 0),
                                           source_ns, data):
            return                                   # the same sample, by another QoS
        if topic not in self._registered:
            # Registered at the first message, when its publishers are known: rosbag2
            # records the QoS they offer.
            self._registered.add(topic)
            publishers = self.get_publishers_info_by_topic(topic)
            self.writer.add_topic(topic, [offered_qos(p.qos_profile) for p in publishers])
        gaps = self.stamp_gaps.get(topic)
        if gaps is not None and len(data) >= 12:
            gaps.add(_stamp_ns(data))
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

    def destroy_node(self) -> None:
        self.finish()
        super().destroy_node()


def format_counts(counts: dict[str, int], losses: dict[str, TopicLoss] | None = None,
                  stamp_missing: dict[str, int | None] | None = None) -> str:
    """The per-topic report printed when a recording ends: messages written, lost by
    sequence numbers (or why unknown), and missing by header stamps."""
    width = max((len(topic) for topic in counts), default=5)
    lines = []
    for topic, count in counts.items():
        line = f'{topic:<{width}}  {count:>9} messages'
        loss = (losses or {}).get(topic)
        if loss is not None:
            line += (f', lost: {loss.method}' if loss.lost is None
                     else f', {loss.lost} lost (publication sequence numbers)')
        missing = (stamp_missing or {}).get(topic)
        if missing is not None:
            line += f', {missing} missing by header stamps'
        lines.append(line)
    lines.append(f'{"total":<{width}}  {sum(counts.values()):>9} messages')
    return '\n'.join(lines)


class StopRequest(StopSignals):
    """SIGINT and SIGTERM as a request to stop, not an immediate shutdown.

    rclpy's own handlers shut the context down at the signal, and whatever DDS has
    received but the node has not yet taken is lost with it: a recorder lagging a
    1 kHz graph by a second would drop a second of every topic.  These handlers only
    note the time (:attr:`at_ns`); the recorder then takes that backlog and closes the
    file.  A second signal means: stop now (it is counted, :attr:`count`, and
    :func:`drain` ends).  The handling is the nodes' :class:`StopSignals`.
    """

    def __init__(self) -> None:
        super().__init__(second_raises=False)


def drain(node: Recorder, executor: Executor, stop: StopSignals) -> None:
    """Take what DDS had received, or had in flight, when the stop was asked for.

    Ends after ``DRAIN_QUIET_S`` without a message (a graph that has stopped), at a
    message received more than ``DRAIN_LATE_S`` after the request (a graph still
    running: the backlog and what was in flight are in), at a second signal, or
    after ``DRAIN_MAX_S``.
    """
    deadline = time.monotonic() + DRAIN_MAX_S
    late_ns = (stop.at_ns or time.time_ns()) + int(DRAIN_LATE_S * 1e9)
    last_taken_at = time.monotonic()
    while stop.count < 2 and time.monotonic() < deadline:
        taken = node.taken
        executor.spin_once(timeout_sec=DRAIN_QUIET_S)   # may run the flush timer instead
        now = time.monotonic()
        if node.taken != taken:
            last_taken_at = now
            if node.last_received_ns > late_ns:
                return
        elif now - last_taken_at >= DRAIN_QUIET_S:
            return


class RecordingFailed(Exception):
    """Writing the bag failed (a full disk); the message is one line for the user."""


def record(parameter_overrides: Sequence[Parameter] = (),
           args: Sequence[str] | None = None) -> tuple[str, dict[str, int], str]:
    """Run a recorder until SIGINT/SIGTERM, then take its backlog and close the file.

    The ros2/examples node structure (init, spin, catch KeyboardInterrupt and
    ExternalShutdownException, destroy_node, try_shutdown), with the spin as a loop
    that checks for a stop request (see :class:`StopRequest` for why).

    :param parameter_overrides: the node's parameters (``output``, ``topics``, ...).
    :param args: command-line arguments for ``rclpy.init`` (``--ros-args ...``).
    :returns: (file written, messages per topic, the per-topic report to print).
    :raises RecordingFailed: when a write failed; the file holds what was written
        before, readable up to its last complete chunk.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopRequest()
    try:
        node = Recorder(parameter_overrides=list(parameter_overrides))
    except BaseException:
        stop.restore()
        rclpy.try_shutdown()
        raise
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print(f'recording to {node.path} (Ctrl-C to stop)', flush=True)
    try:
        while stop.at_ns is None and node.writer.error is None:
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
        if node.writer.error is None:
            drain(node, executor, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.restore()
        node.destroy_node()
        rclpy.try_shutdown()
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
