"""Reading the records of one MCAP file, whole or damaged (ROS-free; the ``mcap``
library for the records, :mod:`.chunk_messages` for the fast path).

A file with a sound summary is read chunk by chunk through its chunk index (the
``mcap`` library's ``SeekingReader`` summary, ``Chunk`` and ``breakup_chunk``), a chunk
without a wanted channel not even decompressed; any other file record by record
(``StreamReader``).  Any writer's layout is read: rosbag2's, ``rosbags``',
``mcap_ros2``'s, any chunk size or compression the ``mcap`` library knows (zstd, lz4,
none), unchunked files.  Chunk CRCs are checked.

Recovery: a file cut short (a recorder killed with SIGKILL, a disk full) is read up
to the last complete record the library can parse and reported cut; a file whose
messages are all there but whose summary or footer is cut off or damaged is read in
full and gets a note saying so.  A chunk that fails its CRC or does not decompress is
skipped, the rest of the file is read, and the skipped chunk is noted (byte range, log
times and, when the file's index tells, the messages per topic it held).
"""
from __future__ import annotations

import os
from collections.abc import Collection
from pathlib import Path
from typing import BinaryIO

from mcap.data_stream import ReadDataStream
from mcap.exceptions import InvalidMagic
from mcap.reader import SeekingReader
from mcap.records import Chunk, ChunkIndex, DataEnd, Footer, MessageIndex, Metadata
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap.summary import Summary

from .chunk_messages import IndexMismatch, decompress, read_offsets, split_chunk
from .errors import BagError
from .file_decoder import FileDecoder
from .recording_info import RECORDING_METADATA
from .topic_columns import BatchSink

_MCAP_MAGIC = b'\x89MCAP0\r\n'


def _summary(stream: BinaryIO) -> Summary | None:
    """The file's summary, or None when it has none or it cannot be read (a cut file)."""
    try:
        stream.seek(0)
        return SeekingReader(stream).get_summary()
    except Exception:  # noqa: BLE001 - no footer or a damaged one: read without it
        return None


def _chunk_message_counts(stream: BinaryIO, offsets: dict[int, int]) -> dict[int, int] | None:
    """Messages per channel id of one chunk, from its message index records (which lie
    outside the chunk, so a damaged chunk still has them); None when unreadable."""
    counts: dict[int, int] = {}
    try:
        for channel_id, offset in offsets.items():
            stream.seek(offset + 1 + 8)                    # past opcode and length
            counts[channel_id] = len(MessageIndex.read(ReadDataStream(stream)).records)
    except Exception:  # noqa: BLE001 - a damaged index: the count is unknown
        return None
    return counts


def _read_by_index(stream: BinaryIO, index: ChunkIndex, decoder: FileDecoder) -> bool:
    """Read one chunk through its message indexes (:mod:`.chunk_messages`): a chunk
    without a wanted channel is not even decompressed.  Returns False when that cannot
    be done (no or wrong index, a chunk that does not read): the caller then reads it
    record by record, which also reports a damaged chunk in the ``mcap`` library's words.
    """
    try:
        offsets = read_offsets(stream, index)
    except IndexMismatch:
        return False
    for channel_id in offsets:
        if channel_id not in decoder.by_channel:
            return False            # the record-by-record read says what is wrong
    wanted = {cid for cid in offsets if decoder.by_channel[cid] is not None}
    if not wanted:
        decoder.message_count += sum(len(o) for o in offsets.values())
        return True
    try:
        stream.seek(index.chunk_start_offset + 1 + 8)          # past opcode and length
        data = decompress(Chunk.read(ReadDataStream(stream)))
        rows, others, count = split_chunk(data, offsets, wanted)
    except BagError:
        raise
    except Exception:  # noqa: BLE001 - IndexMismatch, CRC, zstd, lz4: read it the slow way
        return False
    for record in others:
        decoder.take(record)
    decoder.message_count += count
    for channel_id, channel_rows in rows.items():
        decoder.by_channel[channel_id].add_rows(channel_rows)   # type: ignore[union-attr]
    return True


def _read_indexed(stream: BinaryIO, summary: Summary, decoder: FileDecoder) -> None:
    """Read the chunks the summary indexes, in file order, skipping the message indexes
    (a streaming read parses one record per message there, for nothing).  A chunk that
    does not read (CRC, decompression) is skipped and noted; so is its message count."""
    if summary.statistics is not None:
        decoder.expected = dict(summary.statistics.channel_message_counts)
    for record in (*summary.schemas.values(), *summary.channels.values()):
        decoder.take(record)
    for index in sorted(summary.chunk_indexes, key=lambda i: i.chunk_start_offset):
        if _read_by_index(stream, index, decoder):
            continue
        try:
            stream.seek(index.chunk_start_offset + 1 + 8)      # past opcode and length
            chunk = Chunk.read(ReadDataStream(stream))
            # CRCs on: a damaged chunk must be skipped, not read as different numbers.
            records = breakup_chunk(chunk, validate_crc=True)
        except Exception as error:  # noqa: BLE001 - CRC, zstd, lz4, struct errors alike
            decoder.skip(index.chunk_start_offset, index.chunk_length,
                         (index.message_start_time, index.message_end_time),
                         _chunk_message_counts(stream, index.message_index_offsets), error)
            continue
        for record in records:
            decoder.take(record)
    for metadata_index in summary.metadata_indexes:
        if metadata_index.name == RECORDING_METADATA:
            stream.seek(metadata_index.offset + 1 + 8)
            decoder.take(Metadata.read(ReadDataStream(stream)))


def _read_streaming(stream: BinaryIO, size: int, decoder: FileDecoder,
                    summary: Summary | None) -> bool:
    """Read record by record from the start; returns True when the file was cut short.

    Chunks are taken whole and broken up here, so that one that does not read is
    skipped and the records after it are still read.
    """
    indexes = {i.chunk_start_offset: i for i in summary.chunk_indexes} if summary else {}
    records = StreamReader(stream, emit_chunks=True, validate_crcs=True).records
    read_up_to = 0
    while True:
        position = stream.tell()
        try:
            record = next(records)
        except StopIteration:
            return True   # ended without a footer
        except InvalidMagic:
            raise BagError(f'{decoder.path}: not an MCAP file') from None
        except CRCValidationError as error:
            if isinstance(error.record, DataEnd) and decoder.skipped:
                return False      # the data section's CRC fails because of the skipped chunk
            raise BagError(f'{decoder.path}: damaged outside its chunks ({error})') from None
        except Exception as error:  # noqa: BLE001 - the library signals a cut file
            # with several types (EndOfFile, struct.error, zstd errors, ...)
            if stream.tell() >= size:
                decoder.notes.append(
                    f'{decoder.path.name}: cut short at byte {size}: read every record '
                    f'up to byte {read_up_to} ({100.0 * read_up_to / size:.1f} % of the file)')
                return True
            raise BagError(f'{decoder.path}: unreadable MCAP record before byte '
                           f'{stream.tell()} of {size}: {error}') from None
        kind = type(record)
        if kind is Chunk:
            try:
                chunk_records = breakup_chunk(record, validate_crc=True)
            except Exception as error:  # noqa: BLE001 - CRC, zstd, lz4, struct errors alike
                after = stream.tell()        # the reader has consumed the whole record
                index = indexes.get(position)
                counts = (None if index is None else
                          _chunk_message_counts(stream, index.message_index_offsets))
                stream.seek(after)           # the counts moved it; the reader needs it back
                decoder.skip(position, after - position,
                             (record.message_start_time, record.message_end_time), counts, error)
                read_up_to = stream.tell()
                continue
            for chunk_record in chunk_records:
                decoder.take(chunk_record)
        elif kind is DataEnd or kind is Footer:
            return False   # the rest is the summary: every message has been read
        else:
            decoder.take(record)
        read_up_to = stream.tell()


def read_file(path: Path, wanted: Collection[str] | None,
              sink: BatchSink | None = None, *,
              indexed_only: bool = False) -> tuple[FileDecoder | None, bool]:
    """Read one MCAP file: through its chunk index when it has a sound one, else
    record by record (files cut short, unindexed files).

    :param path: the ``.mcap`` file.
    :param wanted: twin topics to decode; None: every twin topic.
    :param sink: takes each decoded batch (only with a sound index, see ``indexed_only``).
    :param indexed_only: read the file only if it has a sound index.
    :returns: (decoder, truncated); the decoder is None when ``indexed_only`` and the
        file has no sound index.
    :raises BagError: not an MCAP file, or a verdict of :class:`.file_decoder.FileDecoder`.
    """
    try:
        stream = open(path, 'rb')
    except OSError as error:
        raise BagError(f'{path}: {error.strerror or error}') from None
    with stream:
        if stream.read(len(_MCAP_MAGIC)) != _MCAP_MAGIC:
            raise BagError(f'{path}: not an MCAP file')
        size = os.fstat(stream.fileno()).st_size
        summary = _summary(stream)
        if summary is not None and summary.chunk_indexes and summary.statistics is not None:
            decoder = FileDecoder(path, wanted, sink)
            try:
                _read_indexed(stream, summary, decoder)
            except BagError:
                raise                       # our verdicts hold whichever way we read
            except Exception:  # noqa: BLE001 - a damaged index: read from the start
                pass
            else:
                # Every message counted in the statistics was in an indexed chunk, or in
                # a skipped one whose messages the index counts.
                skipped = [c.messages for c in decoder.skipped]
                if all(m is not None for m in skipped) and (
                        decoder.message_count + sum(sum(m.values()) for m in skipped)
                        == summary.statistics.message_count):
                    return decoder, False
        if indexed_only:
            return None, False
        decoder = FileDecoder(path, wanted)
        stream.seek(0)
        cut = _read_streaming(stream, size, decoder, summary)
        if not cut and summary is None:
            decoder.notes.append(f'{path.name}: its summary or footer is missing or damaged '
                                 '(cut off after the last message?); every message was read')
        return decoder, cut
