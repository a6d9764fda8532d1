"""The messages of one MCAP chunk as numpy arrays, found through the chunk's message
indexes instead of record by record (ROS-free).

Why: the ``mcap`` library parses a chunk into one Python ``Message`` object per
message, which costs more than decompressing and decoding it.  A chunk's message
index records (written after the chunk by rosbag2, ``mcap`` and the twin's writer)
give the byte offset of every message in the uncompressed chunk, so the messages of
one channel are gathered with one numpy fancy index (a row of bytes per message) and
decoded as a structured view (:func:`.cdr.decode_rows`).

Nothing is taken on trust: every indexed offset must hold a Message record of its
channel, the records must not overlap, and whatever lies between them must be Schema,
Channel or unknown records (never an unindexed message).  When the index does not
describe the chunk this way, :class:`IndexMismatch` is raised and the caller reads
the chunk record by record as before.

Message record layout (MCAP spec): opcode ``0x05`` (1 byte), record length (uint64,
counted after it), ``channel_id`` uint16, ``sequence`` uint32, ``log_time`` uint64,
``publish_time`` uint64, then the payload: 31 bytes before the payload.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from io import BytesIO
from typing import BinaryIO

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, ChunkIndex, Schema
from numpy.lib.stride_tricks import sliding_window_view

_MESSAGE = 0x05
_MESSAGE_INDEX = 0x07
_SCHEMA = 0x03
_CHANNEL = 0x04
_HEAD = 1 + 8                  # opcode and record length
_PAYLOAD_START = _HEAD + 2 + 4 + 8 + 8
_LOG_TIME = slice(_HEAD + 6, _HEAD + 14)


class IndexMismatch(Exception):
    """The chunk's message indexes do not describe it: read it record by record."""


@dataclass(frozen=True)
class ChannelRows:
    """The messages of one channel in one chunk, in chunk order.

    :param log_time_ns: receive time of each message [ns].
    :param groups: (positions in chunk order, payload rows uint8 of shape (n, bytes))
        per payload length; usually one group.
    """

    log_time_ns: np.ndarray
    groups: tuple[tuple[np.ndarray, np.ndarray], ...]

    def __len__(self) -> int:
        return len(self.log_time_ns)


def read_offsets(stream: BinaryIO, index: ChunkIndex) -> dict[int, np.ndarray]:
    """Byte offsets (uint64, in the uncompressed chunk) of each channel's messages,
    from the chunk's message index records, which lie right after it in the file.

    :raises IndexMismatch: when the records are not where the chunk index says.
    """
    if not index.message_index_offsets:
        return {}
    start = min(index.message_index_offsets.values())
    stream.seek(start)
    region = stream.read(index.message_index_length)
    offsets: dict[int, np.ndarray] = {}
    for channel_id, at in index.message_index_offsets.items():
        head = at - start
        if head < 0 or head + _HEAD + 6 > len(region) or region[head] != _MESSAGE_INDEX:
            raise IndexMismatch(f'no message index record at byte {at}')
        (found_id, size) = struct.unpack_from('<HI', region, head + _HEAD)
        body = head + _HEAD + 6
        if found_id != channel_id or size % 16 or body + size > len(region):
            raise IndexMismatch(f'message index at byte {at} is not channel {channel_id}\'s')
        entries = np.frombuffer(region, dtype='<u8', count=size // 8, offset=body)
        offsets[channel_id] = entries[1::2]          # (log_time, offset) pairs
    return offsets


def decompress(chunk: Chunk) -> bytes:
    """The chunk's records, uncompressed and CRC-checked.

    :raises Exception: whatever the decompressor raises, or ValueError on a CRC
        mismatch (the caller re-reads the chunk with the ``mcap`` library to report it
        in that library's words).
    """
    if chunk.compression == 'zstd':
        import zstandard
        data = zstandard.decompress(chunk.data, chunk.uncompressed_size)
    elif chunk.compression == 'lz4':
        import lz4.frame
        data = lz4.frame.decompress(chunk.data)
    elif chunk.compression == '':
        data = chunk.data
    else:
        raise ValueError(f'unknown compression {chunk.compression!r}')
    if chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError('CRC mismatch')
    return data


def _gather(data: np.ndarray, offsets: np.ndarray, width: int) -> np.ndarray:
    """Rows of ``width`` bytes starting at each offset (one copy, no index array)."""
    return sliding_window_view(data, width)[offsets]


def _between(data: bytes, start: int, end: int) -> list[Schema | Channel]:
    """The records between indexed messages: Schema and Channel records are returned,
    unknown ones skipped (as the ``mcap`` library does); a message there was not in
    the index.

    :raises IndexMismatch: an unindexed message, or records that do not fill the span.
    """
    records: list[Schema | Channel] = []
    position = start
    while position < end:
        if position + _HEAD > end:
            raise IndexMismatch(f'a partial record at byte {position} of the chunk')
        opcode = data[position]
        (length,) = struct.unpack_from('<Q', data, position + 1)
        body_end = position + _HEAD + length
        if opcode == _MESSAGE or body_end > end:
            raise IndexMismatch(f'a record at byte {position} of the chunk is not indexed')
        if opcode in (_SCHEMA, _CHANNEL):
            stream = ReadDataStream(BytesIO(data[position + _HEAD:body_end]))
            records.append(Schema.read(stream) if opcode == _SCHEMA else Channel.read(stream))
        position = body_end
    return records


def split_chunk(data: bytes, offsets: dict[int, np.ndarray],
                wanted: set[int]) -> tuple[dict[int, ChannelRows], list[Schema | Channel], int]:
    """The messages of the ``wanted`` channels of an uncompressed chunk.

    :param data: the chunk's records (:func:`decompress`).
    :param offsets: per channel id, its messages' offsets (:func:`read_offsets`).
    :param wanted: channel ids whose payloads are returned.
    :returns: (rows per wanted channel that has messages, the Schema and Channel records
        of the chunk, messages in the chunk on every channel).
    :raises IndexMismatch: when the index does not account for every message exactly.
    """
    buffer = np.frombuffer(data, dtype=np.uint8)
    size = len(buffer)
    channel_of = [np.full(len(o), cid, dtype=np.int64) for cid, o in offsets.items()]
    starts = np.concatenate([*offsets.values(), np.zeros(0, dtype=np.uint64)]).astype(np.int64)
    count = len(starts)
    if count == 0:
        return {}, _between(data, 0, size), 0
    if starts.min() < 0 or starts.max() > size - _PAYLOAD_START:
        raise IndexMismatch('a message offset beyond the chunk')
    channels = np.concatenate(channel_of)
    order = np.argsort(starts, kind='stable')
    starts, channels = starts[order], channels[order]
    heads = np.ascontiguousarray(_gather(buffer, starts, _PAYLOAD_START))
    lengths = heads[:, 1:_HEAD].copy().view('<u8')[:, 0].astype(np.int64)
    found = heads[:, _HEAD:_HEAD + 2].copy().view('<u2')[:, 0]
    ends = starts + _HEAD + lengths
    if (np.any(heads[:, 0] != _MESSAGE) or np.any(found != channels)
            or np.any(lengths < _PAYLOAD_START - _HEAD) or ends[-1] > size
            or np.any(starts[1:] < ends[:-1])):
        raise IndexMismatch('the message index does not match the chunk\'s records')
    others: list[Schema | Channel] = []
    holes = np.flatnonzero(starts[1:] > ends[:-1])
    for lo, hi in ((0, int(starts[0])), *((int(ends[i]), int(starts[i + 1])) for i in holes),
                   (int(ends[-1]), size)):
        if hi > lo:
            others += _between(data, lo, hi)
    log_times = np.ascontiguousarray(heads[:, _LOG_TIME]).view('<u8')[:, 0].astype(np.int64)
    rows: dict[int, ChannelRows] = {}
    for channel_id in wanted:
        mine = np.flatnonzero(channels == channel_id)
        if len(mine) == 0:
            continue
        payload_lengths = lengths[mine] - (_PAYLOAD_START - _HEAD)
        groups = []
        distinct = ((int(payload_lengths[0]),) if np.all(payload_lengths == payload_lengths[0])
                    else tuple(int(n) for n in sorted(set(payload_lengths.tolist()))))
        for payload in distinct:
            select = (np.arange(len(mine)) if len(distinct) == 1
                      else np.flatnonzero(payload_lengths == payload))
            first = starts[mine[select]] + _PAYLOAD_START
            groups.append((select, _gather(buffer, first, payload)
                           if payload else np.zeros((len(select), 0), dtype=np.uint8)))
        rows[channel_id] = ChannelRows(log_times[mine], tuple(groups))
    return rows, others, count
