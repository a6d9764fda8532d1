"""The MCAP chunk being built, messages added a batch at a time (ROS-free).

Why not the ``mcap`` library's ``ChunkBuilder``: it makes a ``Message`` dataclass per
message and writes its six fields through a ``BytesIO`` one ``struct.pack`` call each,
then seeks back to patch the record length: about a dozen Python calls per message,
which in a composed graph the executor pays for (the writer thread shares the
interpreter lock).  Here adding a batch only keeps references to its lists; the
records are built when the chunk is closed, with numpy, for all its messages at once:
the Message records of one payload length are rows of one structured array (opcode,
length, channel, sequence, log and publish time, payload), so a batch's records are
one slice of it, and each channel's MessageIndex (log time, offset) pairs one array.
The bytes are the MCAP specification's, those the library writes for the same calls
(``tests/bag/test_batch_writer.py`` compares whole files); every other record is
encoded by the library (:mod:`.mcap_batch_writer`).
"""
from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import chain, groupby, repeat

import numpy as np
from mcap.opcode import Opcode

MESSAGE_HEAD_BYTES = 31        # opcode, length, channel, sequence, log time, publish time
MESSAGE_FIELDS_BYTES = MESSAGE_HEAD_BYTES - 9      # the record length without the payload
# opcode, record length, channel id, length of the (log time, offset) pairs
MESSAGE_INDEX_HEAD = struct.Struct('<BQHI')
_SEQUENCE_MASK = 0xFFFFFFFF                         # the record's sequence is uint32
_MESSAGE_HEAD = struct.Struct('<BQHIQQ')             # one Message record's head


def message_rows(payload_bytes: int) -> np.dtype:
    """One Message record with a payload of ``payload_bytes``, as a packed numpy row."""
    return np.dtype({'names': ['opcode', 'length', 'channel', 'sequence', 'log', 'publish',
                               'data'],
                     'formats': ['u1', '<u8', '<u2', '<u4', '<u8', '<u8', f'V{payload_bytes}'],
                     'offsets': [0, 1, 9, 11, 15, 23, 31],
                     'itemsize': MESSAGE_HEAD_BYTES + payload_bytes})


@dataclass
class _Run:
    """Consecutive messages of one channel with payloads of one length."""
    channel_id: int
    payload_bytes: int
    payloads: Sequence[bytes]
    log_times: Sequence[int] | int
    publish_times: Sequence[int]
    first_sequence: int
    offset: int            # of its first record in the chunk [bytes]
    count: int             # messages


class ChunkInProgress:
    """Records of the chunk being built, in order: schemas and channels (encoded, as the
    library writes them) and runs of messages.

    :attr size: bytes of the uncompressed chunk so far (the library's
        ``ChunkBuilder.count``).
    """

    def __init__(self) -> None:
        self.segments: list[bytes | _Run] = []
        self.size = 0
        self.messages = 0
        self._index_cache: dict[int, np.ndarray] | None = None
        self._singles: dict[int, list[int]] = {}   # channel -> log time, offset, ...

    def add_record(self, record: bytes) -> None:
        """A schema or channel record, already encoded."""
        self.segments.append(record)
        self.size += len(record)

    def add_message(self, channel_id: int, data: bytes, log_time: int, publish_time: int,
                    sequence: int) -> None:
        """One message, its record packed now (a run of one would cost more)."""
        self.segments.append(_MESSAGE_HEAD.pack(Opcode.MESSAGE.value,
                                                MESSAGE_FIELDS_BYTES + len(data), channel_id,
                                                sequence & _SEQUENCE_MASK, log_time,
                                                publish_time) + data)
        self._singles.setdefault(channel_id, []).extend((log_time, self.size))
        self.size += MESSAGE_HEAD_BYTES + len(data)
        self.messages += 1

    def add_messages(self, channel_id: int, payloads: Sequence[bytes],
                     log_times: Sequence[int] | int, publish_times: Sequence[int],
                     first_sequence: int, limit_bytes: int) -> int:
        """Append messages of one channel until the chunk grows past ``limit_bytes``.

        :param payloads: the messages' data.
        :param log_times: their log times [ns], one per payload, or one for all.
        :param publish_times: their publish times [ns], one per payload.
        :param first_sequence: the first message's sequence number (then +1 each).
        :param limit_bytes: the chunk is full once its size exceeds this (the
            library's test, after each message).
        :returns: how many of ``payloads`` were added (all, unless the chunk filled:
            the caller then closes it and adds the rest to the next one).
        """
        lengths = list(map(len, payloads))
        if len(set(lengths)) > 1:          # runs of equal length, one after the other
            added = 0
            for length, run in groupby(lengths):
                count = len(list(run))
                end = added + count
                taken = self._add_run(channel_id, length, payloads[added:end],
                                      log_times if isinstance(log_times, int)
                                      else log_times[added:end],
                                      publish_times[added:end], first_sequence + added,
                                      limit_bytes)
                added += taken
                if taken < count or self.size > limit_bytes:
                    break          # the chunk is full
            return added
        if not lengths:
            return 0
        return self._add_run(channel_id, lengths[0], payloads, log_times, publish_times,
                             first_sequence, limit_bytes)

    def _add_run(self, channel_id: int, length: int, payloads: Sequence[bytes],
                 log_times: Sequence[int] | int, publish_times: Sequence[int],
                 first_sequence: int, limit_bytes: int) -> int:
        record = MESSAGE_HEAD_BYTES + length
        count = len(payloads)
        if self.size + count * record > limit_bytes:
            # the library closes the chunk after the message that takes it past the limit
            count = min(count, max(1, (limit_bytes - self.size) // record + 1))
            payloads, publish_times = payloads[:count], publish_times[:count]
            if not isinstance(log_times, int):
                log_times = log_times[:count]
        self.segments.append(_Run(channel_id, length, payloads, log_times, publish_times,
                                  first_sequence, self.size, count))
        self.size += count * record
        self.messages += count
        return count

    def _runs(self) -> list[_Run]:
        return [segment for segment in self.segments if isinstance(segment, _Run)]

    def data(self) -> bytes:
        """The uncompressed chunk: its records in order."""
        blobs: dict[int, memoryview] = {}
        starts: dict[int, int] = {}
        by_length: dict[int, list[_Run]] = {}
        for run in self._runs():
            by_length.setdefault(run.payload_bytes, []).append(run)
        for length, runs in by_length.items():
            blobs[length] = memoryview(_records(length, runs))
            first = 0
            for run in runs:
                starts[id(run)] = first
                first += run.count * (MESSAGE_HEAD_BYTES + length)
        parts = []
        for segment in self.segments:
            if isinstance(segment, bytes):
                parts.append(segment)
                continue
            start = starts[id(segment)]
            parts.append(blobs[segment.payload_bytes][
                start:start + segment.count * (MESSAGE_HEAD_BYTES + segment.payload_bytes)])
        return b''.join(parts)

    def _index(self) -> dict[int, np.ndarray]:
        """channel id -> its messages' (log time, offset) pairs, in arrival order (the
        channels in the order of their first message here, as the library's); built
        once, when the chunk is closed."""
        if self._index_cache is not None:
            return self._index_cache
        runs_of: dict[int, list[_Run]] = {}
        first_offset: dict[int, int] = {}
        for run in self._runs():
            runs_of.setdefault(run.channel_id, []).append(run)
            first_offset.setdefault(run.channel_id, run.offset)
        for channel_id, singles in self._singles.items():
            runs_of.setdefault(channel_id, [])
            first_offset[channel_id] = min(first_offset.get(channel_id, singles[1]), singles[1])
        index = {}
        # channels in the order of their first message in the chunk
        for channel_id in sorted(runs_of, key=first_offset.__getitem__):
            pairs = self._run_pairs(runs_of[channel_id])
            singles = self._singles.get(channel_id)
            if singles:       # merged with the runs' in arrival (= offset) order
                pairs = np.concatenate([pairs, np.array(singles, dtype='<u8').reshape(-1, 2)])
                pairs = pairs[np.argsort(pairs[:, 1], kind='stable')]
            index[channel_id] = pairs
        self._index_cache = index
        return index

    @staticmethod
    def _run_pairs(runs: list[_Run]) -> np.ndarray:
        """(log time, offset) of the runs' messages, in order."""
        if not runs:
            return np.empty((0, 2), dtype='<u8')
        counts = np.array([run.count for run in runs], dtype=np.int64)
        record = np.array([MESSAGE_HEAD_BYTES + run.payload_bytes for run in runs],
                          dtype=np.int64)
        first = np.array([run.offset for run in runs], dtype=np.int64)
        within = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts,
                                                          counts)
        pairs = np.empty((len(within), 2), dtype='<u8')
        pairs[:, 0] = _column(runs, 'log_times')
        pairs[:, 1] = np.repeat(first, counts) + within * np.repeat(record, counts)
        return pairs

    def time_range(self) -> tuple[int, int]:
        """(earliest, latest) log time of the chunk's messages [ns]; the library keeps
        the latest as a max starting from 0."""
        times = np.concatenate([pairs[:, 0] for pairs in self._index().values()])
        return int(times.min()), max(0, int(times.max()))

    def message_index_records(self) -> list[tuple[int, bytes]]:
        """(channel id, encoded MessageIndex record) per channel with messages here."""
        records = []
        for channel_id, pairs in self._index().items():
            body = pairs.tobytes()
            records.append((channel_id, MESSAGE_INDEX_HEAD.pack(
                Opcode.MESSAGE_INDEX.value, 2 + 4 + len(body), channel_id, len(body)) + body))
        return records


def _column(runs: Sequence[_Run], name: str) -> np.ndarray:
    """The runs' log or publish times, one after the other, as uint64 [ns]."""
    values: list[int] = []
    for run in runs:
        times = getattr(run, name)
        values.extend(repeat(times, run.count) if isinstance(times, int) else times)
    return np.array(values, dtype=np.uint64)


def _records(length: int, runs: Sequence[_Run]) -> bytes:
    """The Message records of ``runs`` (payloads of ``length`` bytes), back to back."""
    counts = np.array([run.count for run in runs], dtype=np.int64)
    total = int(counts.sum())
    rows = np.empty(total, dtype=message_rows(length))
    rows['opcode'] = Opcode.MESSAGE.value
    rows['length'] = MESSAGE_FIELDS_BYTES + length
    rows['channel'] = np.repeat([run.channel_id for run in runs], counts)
    first = np.array([run.first_sequence for run in runs], dtype=np.int64)
    starts = np.cumsum(counts) - counts
    rows['sequence'] = (np.arange(total) + np.repeat(first - starts, counts)) & _SEQUENCE_MASK
    rows['log'] = _column(runs, 'log_times')
    rows['publish'] = _column(runs, 'publish_times')
    if length:
        rows['data'] = np.frombuffer(b''.join(chain.from_iterable(run.payloads for run in runs)),
                                     dtype=f'V{length}')
    return rows.tobytes()
