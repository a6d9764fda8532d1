"""The lock-step hot path's messages as CDR bytes, packed and unpacked here (ROS-free).

``CylinderState`` (plant -> controllers) and ``ValveCommand`` (controllers -> plant)
cross the handshake once per step each.  As rclpy message objects each costs a
Python object per field group (the message, its Header, two Times) on the way in and
a Python-to-C conversion on the way out; the plant and the controllers instead take
them raw (``raw=True`` subscriptions: the CDR bytes) and publish bytes, packed with
precompiled :mod:`struct` layouts.  The values are the same float64 bits either way
(tests/graph/test_wire.py compares the bytes with rclpy's own serializer).

The layout (XCDR1 plain CDR, as rmw_fastrtps writes it): a 4-byte encapsulation
header (second byte: 1 = little endian), then the fields aligned to their size
counted from after that header; ``Header`` = ``Time stamp`` (int32 sec, uint32
nanosec) + ``string frame_id`` (uint32 length with the NUL, the bytes, NUL).
"""
from __future__ import annotations

import struct
from typing import NamedTuple

_LE = b'\x00\x01\x00\x00'         # encapsulation: CDR, little endian
_NS = 1_000_000_000
_HEAD = {'<': struct.Struct('<iII'), '>': struct.Struct('>iII')}   # sec, nanosec, strlen
_STATE = {'<': struct.Struct('<dddd'), '>': struct.Struct('>dddd')}
_VALVE = {'<': struct.Struct('<diI'), '>': struct.Struct('>diI')}  # voltage, state_stamp
_HEAD_LE = _HEAD['<']
_STATE_LE = _STATE['<']
_VALVE_LE = _VALVE['<']


class WireError(ValueError):
    """Bytes that are not a valid encoding of the expected type."""


class State(NamedTuple):
    """A ``CylinderState``: stamp [ns], frame id (the plant's run id), position [m],
    velocity [m/s], cap and rod chamber pressures [Pa] (absolute)."""

    stamp_ns: int
    frame_id: str
    position: float
    velocity: float
    pressure_cap: float
    pressure_rod: float


class Command(NamedTuple):
    """A ``ValveCommand``: stamp [ns], frame id (the run answered), voltage [V], and the
    stamp of the state it answers [ns]."""

    stamp_ns: int
    frame_id: str
    voltage: float
    state_stamp_ns: int


def _header_bytes(stamp_ns: int, frame_id: bytes) -> bytes:
    """Encapsulation + Header, padded so that a float64 follows (``frame_id`` with NUL)."""
    sec, nanosec = divmod(stamp_ns, _NS)
    end = 12 + len(frame_id)                  # counted from after the encapsulation
    return _LE + _HEAD_LE.pack(sec, nanosec, len(frame_id)) + frame_id + bytes(-end % 8)


def frame_bytes(frame_id: str) -> bytes:
    """A frame id as CDR string bytes (UTF-8 with its NUL), for the pack functions."""
    return frame_id.encode() + b'\0'


def pack_state(stamp_ns: int, frame: bytes, position: float, velocity: float,
               pressure_cap: float, pressure_rod: float) -> bytes:
    """A ``CylinderState`` as CDR bytes.

    :param frame: the frame id from :func:`frame_bytes`.
    """
    return _header_bytes(stamp_ns, frame) + _STATE_LE.pack(position, velocity, pressure_cap,
                                                           pressure_rod)


def pack_command(stamp_ns: int, frame: bytes, voltage: float, state_stamp_ns: int) -> bytes:
    """A ``ValveCommand`` as CDR bytes (``frame`` from :func:`frame_bytes`)."""
    sec, nanosec = divmod(state_stamp_ns, _NS)
    return _header_bytes(stamp_ns, frame) + _VALVE_LE.pack(voltage, sec, nanosec)


def _unpack_header(data: bytes) -> tuple[str, int, str, int]:
    """(byte order, stamp [ns], frame id, offset of the next float64)."""
    if len(data) < 16 or data[0] != 0 or data[1] > 1:
        raise WireError(f'not a plain CDR encoding ({len(data)} bytes)')
    order = '<' if data[1] else '>'
    sec, nanosec, strlen = _HEAD[order].unpack_from(data, 4)
    end = 16 + strlen
    if strlen < 1 or len(data) < end:
        raise WireError(f'frame_id length {strlen} does not fit in {len(data)} bytes')
    frame_id = data[16:end - 1].decode(errors='replace')
    return order, sec * _NS + nanosec, frame_id, end + (-(end - 4) % 8)


def unpack_state(data: bytes) -> State:
    """A ``CylinderState`` from its CDR bytes.

    :raises WireError: bytes too short or not CDR.
    """
    order, stamp, frame_id, at = _unpack_header(data)
    try:
        return State(stamp, frame_id, *_STATE[order].unpack_from(data, at))
    except struct.error:
        raise WireError(f'a CylinderState needs {at + 32} bytes; got {len(data)}') from None


def unpack_command(data: bytes) -> Command:
    """A ``ValveCommand`` from its CDR bytes.

    :raises WireError: bytes too short or not CDR.
    """
    order, stamp, frame_id, at = _unpack_header(data)
    try:
        voltage, sec, nanosec = _VALVE[order].unpack_from(data, at)
    except struct.error:
        raise WireError(f'a ValveCommand needs {at + 16} bytes; got {len(data)}') from None
    return Command(stamp, frame_id, voltage, sec * _NS + nanosec)
