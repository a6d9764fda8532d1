"""Read a recorded run back from MCAP, ROS-free: ``mcap`` for the container, :mod:`.cdr`
for the messages.

Streaming: a file with a sound summary is read chunk by chunk through its chunk index
(the ``mcap`` library's ``SeekingReader`` summary, ``Chunk`` and ``breakup_chunk``),
any other file record by record (``StreamReader``); messages are decoded in batches
per topic and only the decoded columns are kept, so memory holds one chunk plus the
columns, never the raw messages of the whole bag.  Any writer's layout is read:
rosbag2's, ``rosbags``', ``mcap_ros2``'s, any chunk size or compression the ``mcap``
library knows (zstd, lz4, none), unchunked files, and a rosbag2 bag folder
(``metadata.yaml`` plus its ``.mcap`` files).  Chunk CRCs are checked.

Time and order (see :func:`read_run`): a state's time is its ``header.stamp``, the
plant time it was measured at (exact, even when the recorder took it late or out of
order); a state topic without stamps falls back to ``log_time``.  A setpoint is dated
by its ``header.stamp`` when that stamp is set and on the run's clock, i.e. non-zero
and not later than its receipt (``log_time``): ``pneu launch --sim-time`` stamps its
setpoint 1 ns, the first instant of the run, where it takes effect in lock-step,
however late the recorder hears of it; otherwise (no stamp, as ``ros2 topic pub``
sends, or a publisher stamping with another clock) by its receipt.  Samples are
sorted by these times, so the order in the file does not matter.

A file cut short (a recorder killed with SIGKILL, a disk full) is read up to the last
complete record the library can parse and flagged ``truncated``; a file whose messages
are all there but whose summary or footer is cut off or damaged is read in full and
gets a note saying so.  A chunk that fails its CRC or does not decompress is skipped,
the rest of the file is read, and the skipped chunk is reported (byte range, log
times and, when the file's index tells, the messages per topic it held), so that the
analysis sees the hole it leaves.  The recorder's own count of lost messages (the
``pneu_twin.recording`` metadata record, :mod:`.recording_info`) is read too; a bag
without it has unknown losses.
"""
from __future__ import annotations

import os
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO, Callable

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import InvalidMagic
from mcap.reader import SeekingReader
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Message, MessageIndex,
                          Metadata, Schema)
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap.summary import Summary

from ..run import AxisSeries, Run, SetpointEvents
from . import cdr
from .chunk_messages import ChannelRows, IndexMismatch, decompress, read_offsets, split_chunk
from .recording_info import RECORDING_METADATA, TopicLoss, decode_recording, merge_recordings
from .schemas import SEPARATOR, field_types
from pneu_control.contract import (SETPOINT_A_TOPIC, SETPOINT_B_TOPIC, SETPOINT_TOPIC,
                                   STATE_A_TOPIC, STATE_B_TOPIC, TOPICS_BY_NAME)

# Messages decoded at once per topic: large enough for numpy to pay off, small enough
# that the raw batch stays a few hundred kB.
_BATCH = 4096
_MCAP_MAGIC = b'\x89MCAP0\r\n'
_LOG_TIME = '_log_time_ns'


class BagError(Exception):
    """A bag that cannot be analysed; the message is one line meant for the user."""


@dataclass(frozen=True)
class TopicData:
    """Decoded messages of one topic, in file order.

    :param msgtype: ``pkg/msg/Type``.
    :param log_time_ns: receive time of each message [ns].
    :param columns: decoded fields, see :data:`.cdr.COLUMNS` (times [ns], SI units).
    """

    msgtype: str
    log_time_ns: np.ndarray
    columns: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.log_time_ns)


@dataclass(frozen=True)
class SkippedChunk:
    """A chunk that could not be read and was skipped.

    :param file: the file it is in.
    :param offset: its first byte in the file.
    :param length: its length [bytes].
    :param log_time_ns: (first, last) log time of its messages [ns], None when unknown.
    :param messages: messages per topic it held (from the file's message indexes),
        None when the file does not tell.
    :param reason: why it could not be read.
    """

    file: Path
    offset: int
    length: int
    log_time_ns: tuple[int, int] | None
    messages: dict[str, int] | None
    reason: str

    def describe(self) -> str:
        """One line for the user."""
        held = ('' if self.messages is None else ', holding ' + ', '.join(
            f'{n} on {topic}' for topic, n in sorted(self.messages.items())))
        when = '' if self.log_time_ns is None else (
            f', log times {self.log_time_ns[0] / 1e9:.3f}-{self.log_time_ns[1] / 1e9:.3f} s')
        return (f'skipped the chunk at bytes {self.offset}-{self.offset + self.length} of '
                f'{self.file.name}{when}{held}: {self.reason}')


@dataclass(frozen=True)
class BagContents:
    """What :func:`read_topics` found.

    :param topics: decoded twin topics that have at least one message.
    :param truncated: a file ended before its footer; ``topics`` holds what was readable.
    :param other_topics: topics in the bag that were not decoded (not asked for or
        not twin topics).
    :param files: the ``.mcap`` files read.
    :param skipped: chunks that could not be read.
    :param notes: what the user should know about how the file was read (one line
        each): a missing summary, skipped chunks, where a cut file ends.
    :param losses: the recorder's per-topic delivery counts; None when the bag has no
        ``pneu_twin.recording`` record (losses unknown).
    """

    topics: dict[str, TopicData]
    truncated: bool
    other_topics: tuple[str, ...] = ()
    files: tuple[Path, ...] = field(default_factory=tuple)
    skipped: tuple[SkippedChunk, ...] = ()
    notes: tuple[str, ...] = ()
    losses: dict[str, TopicLoss] | None = None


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


class _TopicAccumulator:
    """Batches raw messages of one topic and decodes them into columns, kept (or given
    to ``sink`` batch by batch, which keeps nothing).

    :param capacity: messages expected (from the file's statistics), 0 when unknown.
    """

    def __init__(self, topic: str, msgtype: str, capacity: int = 0,
                 sink: BatchSink | None = None) -> None:
        self.topic, self.msgtype, self.sink = topic, msgtype, sink
        self.pending: list[Message] = []
        dtypes = {name: np.int64 if name.endswith('_ns') else np.float64
                  for name in cdr.COLUMNS[msgtype]}
        self.store = _GrowingColumns({**dtypes, _LOG_TIME: np.int64},
                                     0 if sink is not None else capacity)

    def _keep(self, decoded: dict[str, np.ndarray]) -> None:
        if self.sink is None:
            self.store.append(decoded)
            return
        log_time = decoded.pop(_LOG_TIME)
        self.sink(self.topic, TopicData(self.msgtype, log_time, decoded))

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
        self._keep(decoded)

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
        self._keep(decoded)

    def result(self) -> TopicData:
        self.decode_pending()
        columns = self.store.result()
        log_time = columns.pop(_LOG_TIME)
        return TopicData(self.msgtype, log_time, columns)


def bag_files(path: str | os.PathLike[str]) -> list[Path]:
    """The ``.mcap`` files of a bag: the file itself, or those of a rosbag2 bag folder.

    :raises BagError: when nothing readable is there.
    """
    bag = Path(path)
    if not bag.exists():
        raise BagError(f'{bag}: no such file or folder')
    if bag.is_file():
        return [bag]
    listed: list[Path] = []
    metadata = bag / 'metadata.yaml'
    if metadata.is_file():
        import yaml   # only for bag folders
        try:
            info = yaml.safe_load(metadata.read_text()) or {}
            names = info.get('rosbag2_bagfile_information', {}).get('relative_file_paths', [])
            listed = [bag / name for name in names if (bag / name).is_file()]
        except (yaml.YAMLError, AttributeError):
            listed = []
    files = listed or sorted(bag.glob('*.mcap'))
    if not files:
        raise BagError(f'{bag}: a folder without .mcap files')
    return files


def _check_schema(topic: str, msgtype: str, schema: Schema | None) -> None:
    """Refuse a channel whose schema defines the type differently from the decoder."""
    if schema is None or schema.encoding != 'ros2msg' or not schema.data:
        return   # nothing to compare with: trust the type name
    text = schema.data.decode('utf-8', errors='replace').split(SEPARATOR, 1)[0]
    found = tuple(field_types(text, msgtype.split('/', 1)[0]))
    if found != cdr.FIELDS[msgtype]:
        fields = ', '.join(f'{t} {n}' for t, n in found) or 'none'
        raise BagError(f'{topic}: the bag defines {msgtype} as ({fields}), '
                       'not as the twin does')


class _FileDecoder:
    """Takes the MCAP records of one file and feeds the twin topics' accumulators."""

    def __init__(self, path: Path, wanted: Collection[str] | None,
                 sink: BatchSink | None = None) -> None:
        self.path, self.wanted, self.sink = path, wanted, sink
        self.schemas: dict[int, Schema] = {}
        self.by_channel: dict[int, _TopicAccumulator | None] = {}
        self.accumulators: dict[str, _TopicAccumulator] = {}
        self.others: set[str] = set()
        self.message_count = 0
        self.expected: dict[int, int] = {}     # channel id -> messages, from statistics
        self.skipped: list[SkippedChunk] = []
        self.notes: list[str] = []
        self.recording: dict[str, TopicLoss] | None = None

    def skip(self, chunk_offset: int, chunk_length: int, log_time_ns: tuple[int, int] | None,
             messages_by_channel: dict[int, int] | None, error: Exception) -> None:
        """Note a chunk that could not be read."""
        messages = None
        if messages_by_channel is not None:
            messages = {}
            for channel_id, count in messages_by_channel.items():
                accumulator = self.by_channel.get(channel_id)
                topic = accumulator.topic if accumulator is not None else f'channel {channel_id}'
                messages[topic] = messages.get(topic, 0) + count
        reason = (f'CRC mismatch ({error})' if isinstance(error, CRCValidationError)
                  else f'{type(error).__name__}: {error}'.splitlines()[0])
        self.skipped.append(SkippedChunk(self.path, chunk_offset, chunk_length, log_time_ns,
                                         messages, reason))

    def take(self, record: object) -> None:
        kind = type(record)
        if kind is Message:
            self.message_count += 1
            accumulator = self.by_channel.get(record.channel_id)
            if accumulator is not None:
                accumulator.add(record)
            elif record.channel_id not in self.by_channel:
                raise BagError(f'{self.path}: a message on channel {record.channel_id}, '
                               'which the file never defines')
        elif kind is Schema:
            self.schemas[record.id] = record
        elif kind is Channel and record.id not in self.by_channel:
            self.by_channel[record.id] = self._accumulator_for(record)
        elif kind is Metadata and record.name == RECORDING_METADATA:
            try:
                self.recording = decode_recording(record.metadata)
            except (ValueError, KeyError, TypeError) as error:
                self.notes.append(f'{self.path.name}: {RECORDING_METADATA} record not '
                                  f'understood ({error}): losses unknown')

    def _accumulator_for(self, channel: Channel) -> _TopicAccumulator | None:
        """The accumulator a channel's messages go to, or None to skip them."""
        topic = channel.topic
        twin = TOPICS_BY_NAME.get(topic)
        if twin is None or (self.wanted is not None and topic not in self.wanted):
            self.others.add(topic)
            return None
        schema = self.schemas.get(channel.schema_id)
        msgtype = schema.name if schema is not None else twin.msgtype
        if msgtype != twin.msgtype:
            raise BagError(f'{self.path}: {topic} carries {msgtype}, the twin publishes '
                           f'{twin.msgtype} there')
        if channel.message_encoding != 'cdr':
            raise BagError(f'{self.path}: {topic} is encoded as '
                           f'{channel.message_encoding!r}, not cdr')
        _check_schema(topic, msgtype, schema)
        if topic not in self.accumulators:
            self.accumulators[topic] = _TopicAccumulator(topic, msgtype,
                                                         self.expected.get(channel.id, 0),
                                                         self.sink)
        return self.accumulators[topic]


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


def _read_by_index(stream: BinaryIO, index: ChunkIndex, decoder: _FileDecoder) -> bool:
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


def _read_indexed(stream: BinaryIO, summary: Summary, decoder: _FileDecoder) -> None:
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


def _read_streaming(stream: BinaryIO, size: int, decoder: _FileDecoder,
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


def _read_file(path: Path, wanted: Collection[str] | None,
               sink: BatchSink | None = None, *,
               indexed_only: bool = False) -> tuple[_FileDecoder | None, bool]:
    """Read one MCAP file: through its chunk index when it has a sound one, else
    record by record (files cut short, unindexed files).  Returns (decoder, truncated);
    with ``indexed_only`` the decoder is None when the file has no sound index."""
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
            decoder = _FileDecoder(path, wanted, sink)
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
        decoder = _FileDecoder(path, wanted)
        stream.seek(0)
        cut = _read_streaming(stream, size, decoder, summary)
        if not cut and summary is None:
            decoder.notes.append(f'{path.name}: its summary or footer is missing or damaged '
                                 '(cut off after the last message?); every message was read')
        return decoder, cut


def _merge(parts: list[TopicData]) -> TopicData:
    if len(parts) == 1:
        return parts[0]
    return TopicData(parts[0].msgtype, np.concatenate([p.log_time_ns for p in parts]),
                     {name: np.concatenate([p.columns[name] for p in parts])
                      for name in parts[0].columns})


def read_topics(path: str | os.PathLike[str],
                topics: Collection[str] | None = None) -> BagContents:
    """Decode the twin's topics of a bag (file or rosbag2 folder).

    :param path: an ``.mcap`` file or a rosbag2 bag folder.
    :param topics: twin topics to decode (default: all twin topics).
    :raises BagError: when the file is missing or not MCAP, a channel of a twin topic
        has another type, encoding or definition, or a message does not decode.
    """
    contents = _read_bag(path, topics, None, indexed_only=False)
    assert contents is not None
    return contents


def stream_topics(path: str | os.PathLike[str], topics: Collection[str] | None,
                  sink: BatchSink) -> BagContents | None:
    """Decode the twin's topics of a bag batch by batch, keeping nothing: each batch
    (a chunk's messages of one topic, in file order) goes to ``sink(topic, data)``.

    Only files with a sound chunk index are streamed (their chunks are read in file
    order, a chunk without a wanted topic is not decompressed).

    :returns: what :func:`read_topics` returns, with ``topics`` empty; None when a file
        has no sound index (cut short, unindexed): what ``sink`` received then is not
        the whole bag and the caller must read it with :func:`read_topics`.
    :raises BagError: as :func:`read_topics`.
    """
    return _read_bag(path, topics, sink, indexed_only=True)


def _read_bag(path: str | os.PathLike[str], topics: Collection[str] | None,
              sink: BatchSink | None, indexed_only: bool) -> BagContents | None:
    files = bag_files(path)
    parts: dict[str, list[TopicData]] = {}
    others: set[str] = set()
    truncated = False
    skipped: list[SkippedChunk] = []
    notes: list[str] = []
    recordings: list[dict[str, TopicLoss] | None] = []
    for file in files:
        decoder, cut = _read_file(file, topics, sink, indexed_only=indexed_only)
        if decoder is None:
            return None
        truncated |= cut
        others |= decoder.others
        skipped += decoder.skipped
        notes += decoder.notes + [chunk.describe() for chunk in decoder.skipped]
        recordings.append(decoder.recording)
        for topic, accumulator in decoder.accumulators.items():
            data = accumulator.result()
            if len(data):
                parts.setdefault(topic, []).append(data)
    decoded = {topic: _merge(datas) for topic, datas in parts.items()}
    # Losses are known only when every file says them.
    losses = (merge_recordings(recordings)   # type: ignore[arg-type]
              if recordings and all(r is not None for r in recordings) else None)
    return BagContents(decoded, truncated, tuple(sorted(others - set(decoded))),
                       tuple(files), tuple(skipped), tuple(notes), losses)


def sample_times_ns(data: TopicData) -> np.ndarray:
    """Each state's time [ns]: ``header.stamp``, or ``log_time`` when no stamp is set."""
    stamps = data.columns.get('stamp_ns')
    if stamps is None or not np.any(stamps):
        return data.log_time_ns
    return stamps


def _axis(data: TopicData) -> AxisSeries:
    """Sorted, one sample per instant (a repeated stamp is the same state resent)."""
    times = sample_times_ns(data)
    order = np.argsort(times, kind='stable')
    if np.all(order[1:] > order[:-1]):
        order = slice(None)          # already in order: no copies
    times = times[order]
    keep = np.ones(len(times), dtype=bool)
    keep[1:] = times[1:] != times[:-1]
    if keep.all():
        keep = slice(None)
    c = data.columns

    def pick(name: str) -> np.ndarray:
        return c[name][order][keep]
    return AxisSeries(t_s=times[keep] / 1e9, position_m=pick('position'),
                      velocity_m_s=pick('velocity'), pressure_cap_pa=pick('pressure_cap'),
                      pressure_rod_pa=pick('pressure_rod'))


def setpoint_events(data: TopicData | None) -> SetpointEvents:
    """Setpoint events, each at its stamp if on the run's clock, else at its receipt."""
    if data is None:
        return SetpointEvents.empty()
    received = data.log_time_ns
    stamps = data.columns.get('stamp_ns')
    on_run_clock = (stamps > 0) & (stamps <= received) if stamps is not None else None
    times = received if stamps is None else np.where(on_run_clock, stamps, received)
    order = np.argsort(times, kind='stable')
    return SetpointEvents(t_s=times[order] / 1e9, position_m=data.columns['position'][order])


RUN_TOPICS = (SETPOINT_TOPIC, SETPOINT_A_TOPIC, SETPOINT_B_TOPIC, STATE_A_TOPIC, STATE_B_TOPIC)


def read_run(path: str | os.PathLike[str]) -> Run:
    """Read a bag of the twin as a :class:`~pneu_twin.run.Run`.

    States are timed by ``header.stamp`` (``log_time`` when a topic has no stamps),
    setpoints by ``log_time`` (their receipt), in seconds of the run's clock (sim time
    in sim-time runs); samples sorted by time.

    :param path: an ``.mcap`` file or a rosbag2 bag folder.
    :raises BagError: not an MCAP file; no messages on ``/pneu/a/state`` or
        ``/pneu/b/state``; no setpoint change on ``/pneu/setpoint`` (see
        :meth:`~pneu_twin.run.Run.setpoint_changes`); and the cases of
        :func:`read_topics`.  A file cut short is not an error: the run has
        ``truncated=True``.
    """
    contents = read_topics(path, RUN_TOPICS)
    cut = ' (the file is truncated)' if contents.truncated else ''
    missing = [t for t in (STATE_A_TOPIC, STATE_B_TOPIC) if t not in contents.topics]
    if missing:
        present = ', '.join(sorted(contents.topics) + list(contents.other_topics)) or 'none'
        raise BagError(f'{path}: no state messages on {" and ".join(missing)}{cut} '
                       f'(topics in the bag: {present})')
    run = Run(a=_axis(contents.topics[STATE_A_TOPIC]), b=_axis(contents.topics[STATE_B_TOPIC]),
              setpoint=setpoint_events(contents.topics.get(SETPOINT_TOPIC)),
              setpoint_a=setpoint_events(contents.topics.get(SETPOINT_A_TOPIC)),
              setpoint_b=setpoint_events(contents.topics.get(SETPOINT_B_TOPIC)),
              truncated=contents.truncated, source=str(path), notes=contents.notes,
              losses=contents.losses)
    if len(run.setpoint.t_s) == 0:
        raise BagError(f'{path}: no setpoint on {SETPOINT_TOPIC}{cut}, so no step to analyse')
    if len(run.setpoint_changes().t_s) == 0:
        raise BagError(f'{path}: the setpoint on {SETPOINT_TOPIC} never changes{cut}, '
                       'so no step to analyse')
    return run

