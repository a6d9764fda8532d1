"""An MCAP file writer taking messages a batch at a time (ROS-free).

The file it writes is the one the ``mcap`` library's ``Writer`` (1.6.0, default
options: chunked, every index, repeated schemas and channels, statistics, summary
offsets, CRCs) writes for the same calls, byte for byte: the same records in the
same order, chunks closed at the same sizes, the same compression call
(``tests/bag/test_batch_writer.py`` compares whole files).  What differs is the cost
per message: the messages of a chunk are packed by :class:`~.mcap_chunk.ChunkInProgress`
(with numpy, all at once when the chunk closes) instead of a dataclass and a dozen
``BytesIO`` calls each; every
other record (header, schema, channel, chunk, chunk index, metadata, statistics,
summary, footer) is encoded by the library's own record classes.
``benchmarks/bench_recorder.py`` measures the difference.
"""
from __future__ import annotations

import struct
import zlib
from collections import defaultdict
from collections.abc import Sequence
from typing import IO

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Metadata,
                          MetadataIndex, Schema, Statistics, SummaryOffset)
from mcap.writer import MCAP0_MAGIC, CompressionType

from .mcap_chunk import ChunkInProgress

try:
    import lz4.frame as lz4_frame
except ImportError:      # the library's writer refuses LZ4 then too
    lz4_frame = None
import zstandard


def _encoded(record) -> bytes:
    """One record as the library encodes it."""
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


class BatchMcapWriter:
    """Writes one MCAP file to ``stream``; the calls are the library ``Writer``'s, plus
    :meth:`add_messages`.

    :param stream: a binary file open for writing (``tell`` must work).
    :param chunk_size: a chunk is closed once it holds more than this [bytes, uncompressed].
    :param compression: chunk compression.
    """

    def __init__(self, stream: IO[bytes], chunk_size: int = 1024 * 1024,
                 compression: CompressionType = CompressionType.ZSTD) -> None:
        if compression == CompressionType.LZ4 and lz4_frame is None:
            raise ValueError('lz4 compression needs the lz4 package')
        self._stream = stream
        self._chunk_size = chunk_size
        self._compression = compression
        self._chunk = ChunkInProgress()
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._statistics = Statistics(
            attachment_count=0, channel_count=0, channel_message_counts=defaultdict(int),
            chunk_count=0, message_count=0, metadata_count=0, message_start_time=0,
            message_end_time=0, schema_count=0)

    def start(self, profile: str = '', library: str = '') -> None:
        self._stream.write(MCAP0_MAGIC)
        self._stream.write(_encoded(Header(profile, library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas.append(schema)
        self._statistics.schema_count += 1
        self._chunk.add_record(_encoded(schema))
        self._maybe_close_chunk()
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str] | None = None) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic,
                          message_encoding=message_encoding, schema_id=schema_id,
                          metadata=dict(metadata or {}))
        self._channels.append(channel)
        self._statistics.channel_count += 1
        self._chunk.add_record(_encoded(channel))
        self._maybe_close_chunk()
        return channel.id

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        """One message (the library's call); sequence as given."""
        stats = self._statistics
        stats.message_start_time = log_time if stats.message_count == 0 \
            else min(log_time, stats.message_start_time)
        stats.message_end_time = max(log_time, stats.message_end_time)
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1
        self._chunk.add_message(channel_id, data, log_time, publish_time, sequence)
        self._maybe_close_chunk()

    def add_messages(self, channel_id: int, payloads: Sequence[bytes],
                     log_times: Sequence[int] | int, publish_times: Sequence[int],
                     first_sequence: int) -> None:
        """Messages of one channel, in order; the i-th has sequence ``first_sequence + i``
        (modulo 2**32, the record's field).

        :param payloads: the messages' data.
        :param log_times: their log times [ns], or one log time for all.
        :param publish_times: their publish times [ns].
        """
        count = len(payloads)
        if count == 0:
            return
        single = isinstance(log_times, int)
        low, high = (log_times, log_times) if single else (min(log_times), max(log_times))
        stats = self._statistics
        stats.message_start_time = low if stats.message_count == 0 \
            else min(low, stats.message_start_time)
        stats.message_end_time = max(high, stats.message_end_time)
        stats.channel_message_counts[channel_id] += count
        stats.message_count += count
        done = 0
        while done < count:
            added = self._chunk.add_messages(
                channel_id, payloads[done:] if done else payloads,
                log_times if single or not done else log_times[done:],
                publish_times[done:] if done else publish_times,
                first_sequence + done, self._chunk_size)
            done += added
            if self._chunk.size > self._chunk_size:
                self._close_chunk()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record where the file stands (the chunk in progress stays open)."""
        offset = self._stream.tell()
        self._statistics.metadata_count += 1
        record = _encoded(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=len(record),
                                                    name=name))
        self._stream.write(record)

    def flush(self) -> None:
        """Close the chunk in progress (if it holds a message) and flush the stream."""
        self._close_chunk()
        self._stream.flush()

    def _maybe_close_chunk(self) -> None:
        if self._chunk.size > self._chunk_size:
            self._close_chunk()

    def _compress(self, data: bytes) -> tuple[str, bytes]:
        if self._compression == CompressionType.ZSTD:
            return 'zstd', zstandard.compress(data)
        if self._compression == CompressionType.LZ4:
            return 'lz4', lz4_frame.compress(data)
        return '', data

    def _close_chunk(self) -> None:
        chunk = self._chunk
        if chunk.messages == 0:
            return       # schemas and channels wait for the next chunk, as the library's
        self._statistics.chunk_count += 1
        data = chunk.data()
        compression, compressed = self._compress(data)
        start, end = chunk.time_range()
        record = _encoded(Chunk(compression=compression, data=compressed,
                                message_start_time=start, message_end_time=end,
                                uncompressed_crc=zlib.crc32(data), uncompressed_size=len(data)))
        chunk_offset = self._stream.tell()
        self._stream.write(record)
        index_offset = chunk_offset + len(record)
        offsets: dict[int, int] = {}
        index_bytes = []
        position = index_offset
        for channel_id, encoded in chunk.message_index_records():
            offsets[channel_id] = position
            index_bytes.append(encoded)
            position += len(encoded)
        self._stream.write(b''.join(index_bytes))
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_offset,
            chunk_length=len(record), message_index_offsets=offsets,
            message_index_length=position - index_offset, compression=compression,
            compressed_size=len(compressed), uncompressed_size=len(data)))
        self._chunk = ChunkInProgress()

    def finish(self) -> None:
        """Close the last chunk; write the data end, the summary (schemas, channels,
        statistics, chunk / attachment / metadata indexes, their offsets) and the footer.
        The stream stays open."""
        self._close_chunk()
        self._stream.write(_encoded(DataEnd(0)))
        summary_start = self._stream.tell()
        groups: list[tuple[Opcode, bytes]] = [
            (Opcode.SCHEMA, b''.join(_encoded(s) for s in self._schemas)),
            (Opcode.CHANNEL, b''.join(_encoded(c) for c in self._channels)),
            (Opcode.STATISTICS, _encoded(self._statistics)),
            (Opcode.CHUNK_INDEX, b''.join(_encoded(i) for i in self._chunk_indexes)),
            (Opcode.ATTACHMENT_INDEX, b''),
            (Opcode.METADATA_INDEX, b''.join(_encoded(i) for i in self._metadata_indexes))]
        summary = bytearray()
        offsets = []
        for opcode, group in groups:
            offsets.append(SummaryOffset(group_opcode=opcode,
                                         group_start=summary_start + len(summary),
                                         group_length=len(group)))
            summary += group
        summary_offset_start = summary_start + len(summary)
        for offset in offsets:
            summary += _encoded(offset)
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack('<BQQQ', Opcode.FOOTER, 8 + 8 + 4,
                                     summary_start if summary else 0, summary_offset_start),
                         crc)
        self._stream.write(summary)
        self._stream.write(_encoded(Footer(summary_start=summary_start if summary else 0,
                                           summary_offset_start=summary_offset_start,
                                           summary_crc=crc)))
        self._stream.write(MCAP0_MAGIC)
