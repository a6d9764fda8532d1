"""A :class:`~.writer.BagWriter` fed through a queue by a thread of its own (ROS-free).

The recorder's executor only appends to a queue (``collections.deque.append`` is
atomic, no lock), one entry per topic and take (:meth:`QueuedWriter.write_batch`); this thread takes everything queued, writes it, and closes a chunk
every ``flush_period_s`` on the steady clock (so a killed recorder leaves a file
readable up to its last flush, and a stalled ``/clock`` does not stop the flushing).
Compression and file writes thus never hold up the taking of messages from DDS.

A write that fails (a full disk: ENOSPC; a file-size limit: EFBIG; an I/O error)
stops the writing: :attr:`QueuedWriter.error` holds it, later messages are dropped
(and counted), and the file is left as it was, readable up to its last complete chunk.
"""
from __future__ import annotations

import errno
import threading
import time
from collections import deque
from collections.abc import Mapping, Sequence

from .cdr import CdrError
from .recording_info import TopicLoss
from .schemas import OfferedQos
from .writer import BagWriter

_IDLE_S = 0.01      # the thread's poll period when the queue is empty [s]


class QueuedWriter:
    """Writes queued messages to ``writer`` from a thread.

    :param writer: the open bag.
    :param flush_period_s: longest time between two flushed chunks [s].
    """

    def __init__(self, writer: BagWriter, flush_period_s: float) -> None:
        self.writer = writer
        self.error: OSError | None = None
        self.dropped = 0                       # messages not written after an error
        self.invalid = 0                       # messages that were not valid CDR
        self._flush_period_s = flush_period_s
        self._queue: deque[tuple] = deque()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='bag-writer', daemon=True)
        self._thread.start()

    def add_topic(self, topic: str, offered_qos: Sequence[OfferedQos] = ()) -> None:
        """Register a channel (before the topic's first message; in queue order)."""
        self._queue.append((topic, None, tuple(offered_qos), None))

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        """Queue one message (see :meth:`BagWriter.write`)."""
        self._queue.append((topic, data, log_time_ns, publish_time_ns))

    def write_batch(self, topic: str, payloads: list[bytes], log_times_ns: list[int] | int,
                    publish_times_ns: list[int]) -> None:
        """Queue messages of one topic, in order (see :meth:`BagWriter.write_batch`):
        one queue entry for the lot."""
        self._queue.append((topic, payloads, log_times_ns, publish_times_ns))

    def backlog(self) -> int:
        """Entries queued (messages, batches, topics), not yet written."""
        return len(self._queue)

    def _run(self) -> None:
        queue, writer = self._queue, self.writer
        next_flush = time.monotonic() + self._flush_period_s
        while True:
            stopping = self._stop.is_set()
            try:
                while queue:
                    topic, data, log_time, publish_time = queue.popleft()
                    if self.error is not None:
                        self.dropped += 0 if data is None else \
                            len(data) if isinstance(data, list) else 1
                    elif data is None:
                        writer.add_topic(topic, offered_qos=log_time)
                    elif isinstance(data, list):
                        self.invalid += writer.write_batch(topic, data, log_time, publish_time)
                    else:
                        try:
                            writer.write(topic, data, log_time, publish_time)
                        except CdrError:
                            self.invalid += 1     # not the topic's type: nothing to keep
                if self.error is None and (stopping or time.monotonic() >= next_flush):
                    if not stopping:
                        writer.flush()
                    next_flush = time.monotonic() + self._flush_period_s
            except OSError as error:
                self.error = error
                writer.abandon()
            except Exception as error:   # e.g. a time outside MCAP's range: never silently
                self.error = OSError(errno.EIO, f'the bag writer failed: {error!r}')
                writer.abandon()
            if stopping and not queue:
                return
            time.sleep(_IDLE_S)

    def close(self, recording: Mapping[str, TopicLoss] | None = None) -> dict[str, int]:
        """Write what is queued, then the summary and footer (unless a write failed).

        :param recording: the delivery counts for the file's metadata record.
        :returns: messages written per topic.
        """
        self._stop.set()
        self._thread.join()
        if self.error is None:
            try:
                return self.writer.close(recording)
            except OSError as error:
                self.error = error
                self.writer.abandon()
        return dict(self.writer.counts)
