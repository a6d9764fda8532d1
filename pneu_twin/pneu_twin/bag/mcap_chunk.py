"""The MCAP chunk being built, messages added a batch at a time (ROS-free).

Why not the ``mcap`` library's ``ChunkBuilder``: it makes a ``Message`` dataclass per
message and writes its six fields through a ``BytesIO`` one ``struct.pack`` call each,
then seeks back to patch the record length: about a dozen Python calls per message,
which in a composed graph the executor pays for (the writer thread shares the
interpreter lock).  Here a message record is one ``struct.pack`` of its fixed 31-byte
head (opcode, length, channel, sequence, log and publish time) plus the payload,
appended to a list, and its message-index entry two integers appended to an
``array``; the records are the MCAP specification's, byte for byte what the library
writes (``tests/bag/test_batch_writer.py`` compares whole files).  Every record but
Message and MessageIndex is still encoded by the library (:mod:`.mcap_batch_writer`).
"""
from __future__ import annotations

import struct
import sys
from array import array
from collections.abc import Iterable, Sequence

from mcap.opcode import Opcode

# opcode, record length, channel id, sequence, log time, publish time (MCAP "Message")
MESSAGE_HEAD = struct.Struct('<BQHIQQ')
MESSAGE_FIELDS_BYTES = MESSAGE_HEAD.size - 9       # the record length without the payload
# opcode, record length, channel id, length of the (log time, offset) pairs
MESSAGE_INDEX_HEAD = struct.Struct('<BQHI')
_SEQUENCE_MASK = 0xFFFFFFFF                         # the record's sequence is uint32
if array('Q').itemsize != 8:                        # the index pairs are written as uint64
    raise ImportError('array("Q") is not 64 bits on this platform')
_BIG_ENDIAN_HOST = sys.byteorder == 'big'


class ChunkInProgress:
    """Records of the chunk being built: schemas and channels (as the library writes
    them, before the messages that use them) and messages, with their index.

    :attr size: bytes of the uncompressed chunk so far (the library's
        ``ChunkBuilder.count``).
    """

    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.size = 0
        self.messages = 0
        # channel id -> (log time, offset) pairs, interleaved, in arrival order
        self.index: dict[int, array] = {}

    def add_record(self, record: bytes) -> None:
        """A schema or channel record, already encoded."""
        self.parts.append(record)
        self.size += len(record)

    def add_messages(self, channel_id: int, payloads: Sequence[bytes],
                     log_times: Iterable[int], publish_times: Iterable[int],
                     first_sequence: int, limit_bytes: int) -> int:
        """Append messages of one channel until the chunk grows past ``limit_bytes``.

        :param payloads: the messages' data.
        :param log_times: their log times [ns], one per payload.
        :param publish_times: their publish times [ns], one per payload.
        :param first_sequence: the first message's sequence number (then +1 each).
        :param limit_bytes: the chunk is full once its size exceeds this (the
            library's test, after each message).
        :returns: how many of ``payloads`` were added (all, unless the chunk filled:
            the caller then closes it and adds the rest to the next one).
        """
        if not payloads:
            return 0
        parts, pack, fields = self.parts, MESSAGE_HEAD.pack, MESSAGE_FIELDS_BYTES
        opcode, mask = Opcode.MESSAGE.value, _SEQUENCE_MASK
        entries = self.index.get(channel_id)
        if entries is None:
            entries = self.index[channel_id] = array('Q')
        add_entry = entries.append
        size = self.size
        head_bytes = MESSAGE_HEAD.size
        sequence = first_sequence
        for data, log_time, publish_time in zip(payloads, log_times, publish_times):
            length = len(data)
            parts.append(pack(opcode, fields + length, channel_id, sequence & mask,
                              log_time, publish_time))
            parts.append(data)
            add_entry(log_time)
            add_entry(size)
            size += head_bytes + length
            sequence += 1
            if size > limit_bytes:
                break
        added = sequence - first_sequence
        self.size = size
        self.messages += added
        return added

    def time_range(self) -> tuple[int, int]:
        """(earliest, latest) log time of the chunk's messages [ns]; the library keeps
        the latest as a max starting from 0."""
        start = min(min(entries[0::2]) for entries in self.index.values() if entries)
        end = max(0, max(max(entries[0::2]) for entries in self.index.values() if entries))
        return start, end

    def data(self) -> bytes:
        """The uncompressed chunk."""
        return b''.join(self.parts)

    def message_index_records(self) -> list[tuple[int, bytes]]:
        """(channel id, encoded MessageIndex record) per channel with messages here,
        in the order of their first message in the chunk (the library's)."""
        records = []
        for channel_id, entries in self.index.items():
            if not entries:
                continue
            pairs = entries
            if _BIG_ENDIAN_HOST:
                pairs = array('Q', entries)
                pairs.byteswap()
            body = pairs.tobytes()
            records.append((channel_id, MESSAGE_INDEX_HEAD.pack(
                Opcode.MESSAGE_INDEX.value, 2 + 4 + len(body), channel_id, len(body)) + body))
        return records
