"""One twin topic's messages decoded into columns, batch after batch (ROS-free).

The container readers (:mod:`.mcap_file`) hand each topic's raw messages, or a
chunk's payloads gathered by their index (:mod:`.chunk_messages`), to a
:class:`TopicAccumulator`, which decodes them with :mod:`.cdr` in batches and keeps
only the decoded columns (or gives each batch to a sink and keeps nothing).
"""
from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Sequence
from typing import Callable

import numpy as np
from mcap.records import Message

from . import cdr
from .chunk_messages import ChannelRows
from .errors import BagError

# RunEnd's column of run ids (header.frame_id): a few records, decoded one by one.
RUN_ID = 'run_id'

# Messages decoded at once per topic: large enough for numpy to pay off, small enough
# that the raw batch stays a few hundred kB.
_BATCH = 4096
_LOG_TIME = '_log_time_ns'


@dataclass(frozen=True)
class TopicData:
    """Decoded messages of one topic, in file order.

    :param msgtype: ``pkg/msg/Type``.
    :param log_time_ns: receive time of each message [ns].
    :param columns: decoded fields, see :data:`.cdr.COLUMNS` (times [ns], SI units);
        RunEnd's also ``run_id``, each record's ``header.frame_id`` (str).
    :param last_frame_id: ``header.frame_id`` of the last message in file order (the
        plant's run id on states); None without messages or for a type without a Header.
    """

    msgtype: str
    log_time_ns: np.ndarray
    columns: dict[str, np.ndarray]
    last_frame_id: str | None = None

    def __len__(self) -> int:
        return len(self.log_time_ns)

    @staticmethod
    def joined(parts: Sequence[TopicData]) -> TopicData:
        """One topic's batches (or files) in one, in their order.

        :param parts: at least one, all of one type with the same columns.
        """
        if len(parts) == 1:
            return parts[0]
        return TopicData(parts[0].msgtype, np.concatenate([p.log_time_ns for p in parts]),
                         {name: np.concatenate([p.columns[name] for p in parts])
                          for name in parts[0].columns},
                         next((p.last_frame_id for p in reversed(parts) if len(p)), None))


class _GrowingColumns:
    """Arrays filled batch after batch: sized up front when the file's statistics tell
    the count (no copy at the end), grown by half when they fill up."""

    def __init__(self, dtypes: dict[str, type], capacity: int) -> None:
        self.filled = 0
        self.arrays = {name: np.empty(capacity, dtype=dtype) for name, dtype in dtypes.items()}

    def append(self, batch: dict[str, np.ndarray]) -> None:
        count = len(next(iter(batch.values())))
        end = self.filled + count
        capacity = len(next(iter(self.arrays.values())))
        if end > capacity:
            grown = max(end, capacity + capacity // 2, 1024)
            for name, array in self.arrays.items():
                bigger = np.empty(grown, dtype=array.dtype)
                bigger[:self.filled] = array[:self.filled]
                self.arrays[name] = bigger
        for name, column in batch.items():
            self.arrays[name][self.filled:end] = column
        self.filled = end

    def result(self) -> dict[str, np.ndarray]:
        return {name: array[:self.filled] for name, array in self.arrays.items()}


# Takes each decoded batch of a topic, in file order, instead of keeping it.
BatchSink = Callable[[str, TopicData], None]


class TopicAccumulator:
    """Batches raw messages of one topic and decodes them into columns, kept (or given
    to ``sink`` batch by batch, which keeps nothing).

    :param topic: the topic's name; ``msgtype``: its type, a key of :data:`.cdr.COLUMNS`.
    :param capacity: messages expected (from the file's statistics), 0 when unknown.
    :param sink: takes each decoded batch instead of keeping it; None: keep them all.
    """

    def __init__(self, topic: str, msgtype: str, capacity: int = 0,
                 sink: BatchSink | None = None) -> None:
        self.topic, self.msgtype, self.sink = topic, msgtype, sink
        self.pending: list[Message] = []
        dtypes: dict[str, type] = {name: np.int64 if name.endswith('_ns') else np.float64
                                   for name in cdr.COLUMNS[msgtype]}
        if msgtype == cdr.RUN_END:
            dtypes[RUN_ID] = object
        self.store = _GrowingColumns({**dtypes, _LOG_TIME: np.int64},
                                     0 if sink is not None else capacity)
        self.last_frame_id: str | None = None

    def _keep(self, decoded: dict[str, np.ndarray], payloads: Sequence[bytes]) -> None:
        """Keep (or sink) one decoded batch; ``payloads`` are its messages in file order
        (only the last is read for its frame id, and RunEnd's each for its run id)."""
        try:
            if self.msgtype != cdr.CLOCK:
                self.last_frame_id = cdr.frame_id(self.msgtype, payloads[-1])
            if self.msgtype == cdr.RUN_END:
                decoded[RUN_ID] = np.array([cdr.frame_id(self.msgtype, p) for p in payloads],
                                           dtype=object)
        except cdr.CdrError as error:
            raise BagError(f'{self.topic}: {error}') from None
        if self.sink is None:
            self.store.append(decoded)
            return
        log_time = decoded.pop(_LOG_TIME)
        self.sink(self.topic, TopicData(self.msgtype, log_time, decoded, self.last_frame_id))

    def add_rows(self, rows: ChannelRows) -> None:
        """Decode one chunk's messages of this topic, gathered by their index."""
        self.decode_pending()                 # keep file order
        try:
            if len(rows.groups) == 1:
                decoded = cdr.decode_rows(self.msgtype, rows.groups[0][1])
            else:
                decoded = {name: np.empty(len(rows), dtype=np.int64 if name.endswith('_ns')
                                          else np.float64) for name in cdr.COLUMNS[self.msgtype]}
                for select, payloads in rows.groups:
                    for name, column in cdr.decode_rows(self.msgtype, payloads).items():
                        decoded[name][select] = column
        except cdr.CdrError as error:
            raise BagError(f'{self.topic}: {error}') from None
        decoded[_LOG_TIME] = rows.log_time_ns
        self._keep(decoded, _rows_in_order(rows, self.msgtype == cdr.RUN_END))

    def add(self, message: Message) -> None:
        self.pending.append(message)
        if len(self.pending) >= _BATCH:
            self.decode_pending()

    def decode_pending(self) -> None:
        if not self.pending:
            return
        batch, self.pending = self.pending, []
        try:
            decoded = cdr.decode_columns(self.msgtype, [m.data for m in batch])
        except cdr.CdrError as error:
            raise BagError(f'{self.topic}: {error}') from None
        decoded[_LOG_TIME] = np.fromiter((m.log_time for m in batch), dtype=np.int64,
                                         count=len(batch))
        self._keep(decoded, [m.data for m in batch])

    def result(self) -> TopicData:
        self.decode_pending()
        columns = self.store.result()
        log_time = columns.pop(_LOG_TIME)
        return TopicData(self.msgtype, log_time, columns, self.last_frame_id)


def _rows_in_order(rows: ChannelRows, every: bool) -> list[bytes]:
    """The payloads of a chunk's rows in chunk order: all of them when ``every``, else
    only the last (one row is all a frame id check reads)."""
    if not every:        # each group's positions are ascending: its last row is its latest
        _, last = max(((int(select[-1]), payloads[-1]) for select, payloads in rows.groups
                       if len(select)), key=lambda position_row: position_row[0])
        return [last.tobytes()]
    placed = sorted((int(at), row.tobytes()) for select, payloads in rows.groups
                    for at, row in zip(select, payloads))
    return [payload for _, payload in placed]
