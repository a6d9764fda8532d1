"""The check every payload passes before it is written to a bag (ROS-free).

:func:`.cdr.serialized_size` refuses what is not a valid encoding of the topic's type
(encapsulation, frame_id length, enough bytes) and says where the encoding ends (the
rest is trailing padding, cut).  Its answer depends only on the payload's length, its
first two bytes and, for a type with a Header, its frame_id length field (bytes 12-15),
so for the twin's types it is remembered per (type, those bytes): the graph's fixed-size messages are
checked once, a batch whose payloads agree in every byte the check reads is checked
by its first, and a payload that differs in any of them is checked afresh.  No payload
the check would refuse can reach the file.
"""
from __future__ import annotations

from collections.abc import Sequence

from . import cdr

_READ_AT = (0, 1, 12, 13, 14, 15)    # the bytes serialized_size reads (and the length)
# the types whose size is known to be read from those bytes alone (a Header, or Clock's
# fixed 12 bytes); any other type is checked in full, payload by payload
_REMEMBERED = frozenset((cdr.CYLINDER_STATE, cdr.VALVE_COMMAND, cdr.SETPOINT, cdr.CLOCK))


class PayloadCheck:
    """:func:`.cdr.serialized_size`, remembered by exactly what it reads."""

    def __init__(self) -> None:
        self._sizes: dict[tuple, int] = {}     # (type, length, bytes 0-1, 12-15) -> size

    def batch(self, msgtype: str, payloads: Sequence[bytes]) -> tuple[list[bytes], list[int]]:
        """Payloads of one type checked: (the valid ones, trailing padding cut, in order;
        the indexes of the others)."""
        kept = self._uniform(msgtype, payloads) if msgtype in _REMEMBERED else None
        if kept is not None:
            return kept, []
        return self._each(msgtype, payloads)

    def _uniform(self, msgtype: str, payloads: Sequence[bytes]) -> list[bytes] | None:
        """``payloads`` checked and trimmed, when they all have the same length and the
        same bytes where :func:`.cdr.serialized_size` reads (0-1 and 12-15): then its
        answer is the same for all, so the first one's is theirs.  None otherwise
        (they are checked one by one)."""
        first = payloads[0] if payloads else b''
        length = len(first)
        if length < 2 or len(set(map(len, payloads))) != 1:
            return None
        joined = b''.join(payloads)
        count = len(payloads)
        for position in _READ_AT:
            if position >= length:
                break              # a shorter payload: the check reads no further
            if joined[position::length] != first[position:position + 1] * count:
                return None
        try:
            size = self.size(msgtype, first)
        except cdr.CdrError:
            return None        # each one refused (and counted) on its own
        return list(payloads) if size == length else [data[:size] for data in payloads]

    def _each(self, msgtype: str, payloads: Sequence[bytes]) -> tuple[list[bytes], list[int]]:
        """``payloads`` checked one by one: (the valid ones trimmed, indexes of the others)."""
        kept: list[bytes] = []
        invalid: list[int] = []
        for i, data in enumerate(payloads):
            try:
                size = self.size(msgtype, data)
            except cdr.CdrError:
                invalid.append(i)
                continue
            kept.append(data if len(data) == size else data[:size])
        return kept, invalid

    def size(self, msgtype: str, data: bytes) -> int:
        """:func:`.cdr.serialized_size` of one payload [bytes].

        :raises cdr.CdrError: when it is not a valid encoding of ``msgtype``.
        """
        if msgtype not in _REMEMBERED:
            return cdr.serialized_size(msgtype, data)
        key = (msgtype, len(data), data[:2], data[12:16])
        size = self._sizes.get(key)
        if size is None:
            size = self._sizes[key] = cdr.serialized_size(msgtype, data)
        return size
