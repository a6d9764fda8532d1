"""Write the twin's topics to one MCAP file the way rosbag2 (Jazzy) does, ROS-free.

Profile ``ros2``, ``ros2msg`` schemas with their dependencies, ``cdr`` channels with
``offered_qos_profiles`` and ``topic_type_hash`` metadata, chunked and compressed by
:class:`~.mcap_batch_writer.BatchMcapWriter` (the file the ``mcap`` library's writer
writes, byte for byte, at a fraction of its cost per message; ``engine='mcap'`` keeps the
library's writer itself, the baseline of ``benchmarks/bench_recorder.py``).  The recorder
node feeds it raw CDR as received, a batch per topic and take (:meth:`BagWriter.write_batch`);
the benchmark and the tests feed it synthetic messages (:func:`~.cdr.encode_message`).

Every payload is checked against its type before it is written, and trailing padding
cut (:mod:`.payload_check`).

A recording must survive its process: :meth:`BagWriter.flush` closes the chunk in
progress and hands it to the OS, so a process killed outright (SIGKILL) leaves a file
readable up to its last flushed chunk; :meth:`BagWriter.close` writes the summary and
footer that make the file complete.
"""
from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType

from mcap.writer import CompressionType, Writer

from pneu_control.contract import TOPICS_BY_NAME

from . import cdr
from .mcap_batch_writer import BatchMcapWriter
from .payload_check import PayloadCheck
from .recording_info import RECORDING_METADATA, TopicLoss, encode_recording
from .schemas import OfferedQos, offered_qos_yaml, ros2msg_schema, type_hash

LIBRARY = 'pneu-twin bag writer (mcap-python)'
# Free space a recording needs to start [bytes]: a minute of the graph at 1 kHz is
# about 12 MB compressed; below this a recording would fill the disk within seconds.
MIN_FREE_BYTES_FOR_A_BAG = 16 * 1024 * 1024


class OutputPathError(ValueError):
    """An output file that cannot be written; the message is one line naming the option."""


def check_writable(path: str | os.PathLike[str], *, option: str, overwrite: bool = True,
                   min_free_bytes: int = 0) -> Path:
    """Refuse, before any work is done, an output file that cannot be written.

    One check for every output of the ``pneu`` commands (a bag, a plot, a report):
    the folder exists and is a folder, a file can be created in it (this catches
    read-only file systems and permissions, also for root, by creating and removing a
    temporary file), the path is not a folder, an existing file is not replaced
    unless ``overwrite``, and at least ``min_free_bytes`` are free.

    :param path: the file to be written.
    :param option: the option or argument that named it, for the message (``--plot``).
    :param overwrite: an existing file may be replaced.
    :param min_free_bytes: least free space on the folder's file system [bytes].
    :returns: ``path`` as a :class:`~pathlib.Path`.
    :raises OutputPathError: naming the option, the path and what is wrong.
    """
    out = Path(path)
    folder = out.parent
    if not folder.exists():
        raise OutputPathError(f'{option}: folder {folder} does not exist')
    if not folder.is_dir():
        raise OutputPathError(f'{option}: {folder} is not a folder')
    if out.is_dir():
        raise OutputPathError(f'{option}: {out} is a folder, not a file')
    if out.exists() and not overwrite:
        raise OutputPathError(f'{option}: {out} exists (it is not replaced)')
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix='.pneu-write-check-'):
            pass
    except OSError as error:
        reason = ('read-only file system' if error.errno == errno.EROFS
                  else error.strerror or str(error))
        raise OutputPathError(f'{option}: cannot write in {folder}: {reason}') from None
    if min_free_bytes:
        stats = os.statvfs(folder)
        free = stats.f_bavail * stats.f_frsize
        if free < min_free_bytes:
            raise OutputPathError(f'{option}: only {free / 1e6:.1f} MB free in {folder}; '
                                  f'a recording needs at least {min_free_bytes / 1e6:.0f} MB')
    return out
COMPRESSIONS = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE}
ENGINES = ('batch', 'mcap')     # our batch writer (the default); the library's Writer


class BagWriter:
    """One MCAP file being written.

    :param path: the ``.mcap`` file to create.
    :param compression: chunk compression, ``zstd`` (rosbag2's default), ``lz4`` or ``none``.
    :param chunk_size_bytes: a chunk is closed once it holds this many bytes
        (uncompressed); :meth:`flush` closes one earlier.
    :param overwrite: replace an existing file instead of refusing.
    :param prefixes: ament prefixes for the schemas and type hashes (default:
        ``AMENT_PREFIX_PATH``).
    :param engine: ``'batch'`` (:class:`~.mcap_batch_writer.BatchMcapWriter`) or
        ``'mcap'`` (the library's ``Writer``, one call per message: the baseline); both
        write the same file.
    :raises FileExistsError: when ``path`` exists and ``overwrite`` is False.
    """

    def __init__(self, path: str | os.PathLike[str], *, compression: str = 'zstd',
                 chunk_size_bytes: int = 1024 * 1024, overwrite: bool = False,
                 prefixes: Sequence[Path] | None = None, engine: str = 'batch') -> None:
        if compression not in COMPRESSIONS:
            raise ValueError(f'compression {compression!r}: one of {", ".join(COMPRESSIONS)}')
        if engine not in ENGINES:
            raise ValueError(f'engine {engine!r}: one of {", ".join(ENGINES)}')
        self.path = Path(path)
        self.engine = engine
        self._prefixes = prefixes
        self._file = open(self.path, 'wb' if overwrite else 'xb')
        make = BatchMcapWriter if engine == 'batch' else Writer
        self._mcap = make(self._file, chunk_size=chunk_size_bytes,
                          compression=COMPRESSIONS[compression])
        self._check = PayloadCheck()
        self._mcap.start(profile='ros2', library=LIBRARY)
        self._schema_ids: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}    # topic -> (channel id, msgtype)
        self._sequence: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self._closed = False

    def add_topic(self, topic: str, msgtype: str | None = None,
                  offered_qos: Sequence[OfferedQos] = ()) -> None:
        """Register a channel (once per topic; later calls are ignored).

        :param topic: topic name; a twin topic needs no ``msgtype``.
        :param msgtype: ``pkg/msg/Type``; one of the types :mod:`.cdr` knows.
        :param offered_qos: the QoS the topic's publishers offer, for the metadata.
        """
        if topic in self._channels:
            return
        if msgtype is None:
            if topic not in TOPICS_BY_NAME:
                raise ValueError(f'{topic} is not a twin topic: give its msgtype')
            msgtype = TOPICS_BY_NAME[topic].msgtype
        if msgtype not in cdr.COLUMNS:
            raise ValueError(f'{msgtype}: only the twin types can be written '
                             f'({", ".join(cdr.COLUMNS)})')
        if msgtype not in self._schema_ids:
            self._schema_ids[msgtype] = self._mcap.register_schema(
                name=msgtype, encoding='ros2msg',
                data=ros2msg_schema(msgtype, self._prefixes).encode())
        metadata = {'offered_qos_profiles': offered_qos_yaml(offered_qos),
                    'topic_type_hash': type_hash(msgtype, self._prefixes)}
        channel_id = self._mcap.register_channel(topic=topic, message_encoding='cdr',
                                                 schema_id=self._schema_ids[msgtype],
                                                 metadata=metadata)
        self._channels[topic] = (channel_id, msgtype)
        self._sequence[topic] = 0
        self.counts[topic] = 0

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized message.

        Trailing padding after the CDR encoding is cut off: rclpy's serializer may
        leave some, and ``rosbags`` refuses a message with more than 3 bytes left over.

        :param topic: a topic registered with :meth:`add_topic`.
        :param data: the message's CDR bytes (encapsulation header included).
        :param log_time_ns: receive time [ns] (the recorder's clock; sim time in
            sim-time runs).
        :param publish_time_ns: send time [ns]; default ``log_time_ns``.
        :raises KeyError: for a topic not registered.
        :raises cdr.CdrError: when ``data`` is not a valid encoding of the topic's type.
        """
        channel_id, msgtype = self._channels[topic]
        size = cdr.serialized_size(msgtype, data)
        if len(data) > size:
            data = data[:size]
        self._sequence[topic] += 1
        self._mcap.add_message(channel_id=channel_id, log_time=log_time_ns, data=data,
                               publish_time=log_time_ns if publish_time_ns is None
                               else publish_time_ns,
                               sequence=self._sequence[topic] & 0xFFFFFFFF)
        self.counts[topic] += 1

    def write_batch(self, topic: str, payloads: Sequence[bytes], log_times_ns: Sequence[int] | int,
                    publish_times_ns: Sequence[int]) -> int:
        """Append messages of one topic, in order (as :meth:`write` one by one, whose
        file this is, byte for byte); a payload that is not a valid encoding of the
        topic's type is left out.

        :param payloads: the messages' CDR bytes.
        :param log_times_ns: their receive times [ns], or one receive time for all.
        :param publish_times_ns: their send times [ns].
        :returns: how many payloads were left out as invalid.
        :raises KeyError: for a topic not registered.
        """
        channel_id, msgtype = self._channels[topic]
        kept, invalid = self._check.batch(msgtype, payloads)
        if invalid:
            valid = sorted(set(range(len(payloads))) - set(invalid))
            if not isinstance(log_times_ns, int):
                log_times_ns = [log_times_ns[i] for i in valid]
            publish_times_ns = [publish_times_ns[i] for i in valid]
        if self.engine == 'mcap':
            self._write_each(topic, kept, log_times_ns, publish_times_ns)
        else:
            self._mcap.add_messages(channel_id, kept, log_times_ns, publish_times_ns,
                                    self._sequence[topic] + 1)
            self._sequence[topic] += len(kept)
            self.counts[topic] += len(kept)
        return len(invalid)

    def _write_each(self, topic: str, payloads: Sequence[bytes],
                    log_times_ns: Sequence[int] | int, publish_times_ns: Sequence[int]) -> None:
        """The baseline: the library's writer, one call per message."""
        if isinstance(log_times_ns, int):
            log_times_ns = [log_times_ns] * len(payloads)
        for data, log_time, publish_time in zip(payloads, log_times_ns, publish_times_ns):
            self.write(topic, data, log_time, publish_time)

    def flush(self) -> None:
        """Close the chunk in progress and hand everything written so far to the OS."""
        if not self._closed:
            self._mcap.flush()

    def close(self, recording: Mapping[str, TopicLoss] | None = None) -> dict[str, int]:
        """Finish the file (summary, footer) and close it; idempotent.

        :param recording: per-topic delivery counts, written as the
            ``pneu_twin.recording`` metadata record (the recorder's; see
            :mod:`.recording_info`); None writes none.
        :returns: messages written per topic.
        """
        if not self._closed:
            self._closed = True
            try:
                if recording is not None:
                    self._mcap.add_metadata(RECORDING_METADATA,
                                            encode_recording(recording, LIBRARY))
                self._mcap.finish()
            finally:
                self._file.close()
        return dict(self.counts)

    def abandon(self) -> None:
        """Close the file after a write failed (a full disk): no summary, no footer,
        no further write; the file stays readable up to its last complete chunk."""
        if not self._closed:
            self._closed = True
            try:
                self._file.close()     # closes the descriptor even when the flush fails
            except (OSError, ValueError):
                pass

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
