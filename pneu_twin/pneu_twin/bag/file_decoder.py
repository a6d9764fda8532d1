"""The MCAP records of one file fed to the twin topics' accumulators (ROS-free).

:class:`FileDecoder` takes records in whatever order the container readers
(:mod:`.mcap_file`) find them: schemas, channels (a twin topic's channel is checked
against the twin's type, encoding and definition before any message is decoded),
messages, the recorder's ``pneu_twin.recording`` metadata; it notes the chunks that
could not be read (:class:`SkippedChunk`).
"""
from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError

from pneu_control.contract import TOPICS_BY_NAME

from .cdr_layout import FIELDS
from .errors import BagError
from .recording_info import RECORDING_METADATA, TopicLoss, decode_recording
from .schemas import SEPARATOR, field_types
from .topic_columns import BatchSink, TopicAccumulator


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


def _check_schema(topic: str, msgtype: str, schema: Schema | None) -> None:
    """Refuse a channel whose schema defines the type differently from the decoder."""
    if schema is None or schema.encoding != 'ros2msg' or not schema.data:
        return   # nothing to compare with: trust the type name
    text = schema.data.decode('utf-8', errors='replace').split(SEPARATOR, 1)[0]
    found = tuple(field_types(text, msgtype.split('/', 1)[0]))
    if found != FIELDS[msgtype]:
        fields = ', '.join(f'{t} {n}' for t, n in found) or 'none'
        raise BagError(f'{topic}: the bag defines {msgtype} as ({fields}), '
                       'not as the twin does')


class FileDecoder:
    """Takes the MCAP records of one file and feeds the twin topics' accumulators.

    :param path: the file (for messages to the user).
    :param wanted: twin topics to decode; None: every twin topic.
    :param sink: given to the accumulators (see :class:`.topic_columns.TopicAccumulator`).
    """

    def __init__(self, path: Path, wanted: Collection[str] | None,
                 sink: BatchSink | None = None) -> None:
        self.path, self.wanted, self.sink = path, wanted, sink
        self.schemas: dict[int, Schema] = {}
        self.by_channel: dict[int, TopicAccumulator | None] = {}
        self.accumulators: dict[str, TopicAccumulator] = {}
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
        """One record of the file; records other than those below are ignored."""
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

    def _accumulator_for(self, channel: Channel) -> TopicAccumulator | None:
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
            self.accumulators[topic] = TopicAccumulator(topic, msgtype,
                                                        self.expected.get(channel.id, 0),
                                                        self.sink)
        return self.accumulators[topic]

