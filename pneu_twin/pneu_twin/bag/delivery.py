"""Counting what a recorder received and what it lost, per topic (ROS-free).

Losses are measured, not guessed: every DDS sample carries its writer's publication
sequence number (1, 2, 3, ... per publisher with rmw_fastrtps), and a gap between two
numbers received is that many samples that never arrived (a reliable writer's history
overwrote them before the reader took them, or the reader's own history did).
Counted from the first sample received: what a publisher sent before the recorder
matched it is not a loss of the recording.  rclpy gives no publisher id with a
sample, so on a topic with several publishers at once the numbers interleave and
cannot be attributed: the count is then *unknown*, never a guess.  A number at or
below the last one (a publisher replaced by another, as each ``pneu setpoint`` call
is) starts a new sequence.

Two subscriptions of one topic (different QoS, so that publishers of every profile
match) deliver one sample twice: exact duplicates (same sequence number, source
time and bytes) are dropped here.

:class:`StampGaps` is the second, independent check for periodic streams: gaps in
the header stamps longer than 1.5 periods, counted in missing periods.
"""
from __future__ import annotations

import operator
from array import array
from collections import deque
from collections.abc import Sequence

import numpy as np

from .recording_info import BY_SEQUENCE, BY_SEQUENCE_SEVERAL, NO_SEQUENCE, TopicLoss

_RECENT = 64      # samples remembered for duplicate detection (setpoint rates: plenty)
_HEAD_BYTES = 12  # CDR encapsulation header + builtin_interfaces/Time


class TopicDelivery:
    """Received and lost samples of one topic.

    :param dedup: drop exact duplicates (topics with more than one subscription).
    """

    def __init__(self, dedup: bool = False) -> None:
        self.received = 0
        self.lost = 0
        self.duplicates = 0
        self.several_publishers = False     # set by the node from graph introspection
        self._no_sequence = False
        self._last: int | None = None
        self._dedup = dedup
        self._recent: deque[tuple[int, int, bytes]] = deque(maxlen=_RECENT)
        self._recent_set: set[tuple[int, int, bytes]] = set()

    def accept(self, sequence: int, source_ns: int, data: bytes) -> bool:
        """Count one sample; False when it is a duplicate to drop.

        :param sequence: the publication sequence number (0 or less: not given).
        :param source_ns: the publisher's source timestamp [ns].
        :param data: the serialized message.
        """
        if self._dedup:
            key = (sequence, source_ns, data)
            if key in self._recent_set:
                self.duplicates += 1
                return False
            if len(self._recent) == self._recent.maxlen:
                self._recent_set.discard(self._recent[0])
            self._recent.append(key)
            self._recent_set.add(key)
        self.received += 1
        if sequence <= 0:
            self._no_sequence = True
        elif self._last is None or sequence <= self._last:
            self._last = sequence              # first sample, or another publisher's
        else:
            self.lost += sequence - self._last - 1
            self._last = sequence
        return True

    def accept_batch(self, sequences: Sequence[int], source_ns: Sequence[int],
                     payloads: Sequence[bytes]) -> list[int] | None:
        """:meth:`accept` for samples in the order taken, counted as one by one.

        A run of positive, increasing sequence numbers (one publisher sending: the
        streams, every take) is counted without a Python step per sample.

        :returns: None when every sample is kept, else the indexes of those kept.
        """
        if self._dedup:
            kept = [i for i, sample in enumerate(zip(sequences, source_ns, payloads))
                    if self.accept(*sample)]
            return None if len(kept) == len(payloads) else kept
        count = len(sequences)
        if count == 0:
            return None
        first, last = sequences[0], sequences[-1]
        if first > 0 and all(map(operator.lt, sequences, sequences[1:])):
            # what accept() counts for a run: a first sample at or below the last one
            # starts a new sequence; every later one adds its gap to the one before
            gaps = last - first - (count - 1)
            if self._last is not None and first > self._last:
                gaps += first - self._last - 1
            self.lost += gaps
            self._last = last
            self.received += count
            return None
        for sequence in sequences:
            self.accept(sequence, 0, b'')
        return None

    def result(self) -> TopicLoss:
        if self._no_sequence:
            return TopicLoss(self.received, None, NO_SEQUENCE)
        if self.several_publishers:
            return TopicLoss(self.received, None, BY_SEQUENCE_SEVERAL)
        return TopicLoss(self.received, self.lost, BY_SEQUENCE)


class StampGaps:
    """Header stamps of a periodic stream, for counting the periods missing from it.

    Kept as the payloads' first 12 bytes (encapsulation header and stamp), decoded
    when asked: a slice per message instead of a decode per message on the hot path.
    """

    def __init__(self) -> None:
        self._stamps = array('q')
        self._heads = bytearray()

    def add(self, stamp_ns: int) -> None:
        self._stamps.append(stamp_ns)

    def add_payloads(self, payloads: Sequence[bytes]) -> None:
        """The stamps of serialized twin messages (those shorter than a stamp skipped)."""
        self._heads += b''.join([data[:_HEAD_BYTES] for data in payloads
                                 if len(data) >= _HEAD_BYTES])

    def stamps_ns(self) -> np.ndarray:
        """Every stamp added [ns], in the order added (:meth:`add` ones first)."""
        heads = np.frombuffer(bytes(self._heads), dtype=np.uint8).reshape(-1, _HEAD_BYTES)
        little = (heads[:, 1] & 1).astype(bool)      # as raw_stamp_ns reads the header
        fields = np.ascontiguousarray(heads[:, 4:12])
        sec = np.where(little, fields[:, :4].copy().view('<i4')[:, 0],
                       fields[:, :4].copy().view('>i4')[:, 0]).astype(np.int64)
        nanosec = np.where(little, fields[:, 4:].copy().view('<u4')[:, 0],
                           fields[:, 4:].copy().view('>u4')[:, 0]).astype(np.int64)
        return np.concatenate([np.frombuffer(self._stamps, dtype=np.int64),
                               sec * 1_000_000_000 + nanosec])

    def missing(self) -> int | None:
        """Samples missing between the first and the last stamp, taking the median
        spacing as the period; None with fewer than 3 distinct stamps."""
        stamps = np.unique(self.stamps_ns())
        if len(stamps) < 3:
            return None
        spacing = np.diff(stamps)
        period = float(np.median(spacing))
        gaps = spacing[spacing > 1.5 * period]
        return int(np.sum(np.rint(gaps / period) - 1))
