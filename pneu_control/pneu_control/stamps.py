"""``builtin_interfaces/Time`` stamps as integer nanoseconds and back (the twin keys
states by stamp, so every node converts the same way, exactly)."""
from __future__ import annotations

import struct


def stamp_ns(stamp) -> int:
    """A ``builtin_interfaces/Time`` as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def set_stamp(stamp, t_ns: int) -> None:
    """Write integer nanoseconds into a ``builtin_interfaces/Time``."""
    stamp.sec, stamp.nanosec = divmod(int(t_ns), 1_000_000_000)


def raw_stamp_ns(data: bytes | memoryview) -> int:
    """Header stamp (or ``Clock.clock``) of a serialized twin message [ns].

    Every twin type starts with a ``builtin_interfaces/Time`` right after the 4-byte
    CDR encapsulation header (little or big endian, as its second byte says).

    :raises ValueError: on a payload shorter than that.
    """
    if len(data) < 12:
        raise ValueError(f'a twin message has at least 12 bytes; got {len(data)}')
    endian = '<' if data[1] & 1 else '>'
    sec, nanosec = struct.unpack_from(endian + 'iI', data, 4)
    return sec * 1_000_000_000 + nanosec
