"""The lock-step hot path's messages as CDR bytes, packed and unpacked here (ROS-free).

``CylinderState`` (plant -> controllers) and ``ValveCommand`` (controllers -> plant)
cross the handshake once per step each.  As rclpy message objects each costs a
Python object per field group (the message, its Header, two Times) on the way in and
a Python-to-C conversion on the way out; the plant and the controllers instead take
them raw (``raw=True`` subscriptions: the CDR bytes) and publish bytes, packed with
precompiled :mod:`struct` layouts.  The values are the same float64 bits either way
(tests/graph/test_wire.py compares the bytes with rclpy's own serializer).
Each message is packed and, in the usual little-endian case, unpacked by one
:class:`struct.Struct` call: the layout depends only on the frame id's length, so
one Struct per length is compiled once (:func:`_layout`) and the run id's text is
decoded once (:func:`_frame_text`); 1-4 us per message less than field group by
field group (benchmarks/bench_graph.py, issue 12).  The nodes' hot paths go one step
further: with the layout of their run's frame id (:func:`state_struct`,
:func:`command_struct`) they pack and unpack without these functions' calls, and fall
back to them for anything that does not fit that layout.

The layout (XCDR1 plain CDR, as rmw_fastrtps writes it): a 4-byte encapsulation
header (second byte: 1 = little endian), then the fields aligned to their size
counted from after that header; ``Header`` = ``Time stamp`` (int32 sec, uint32
nanosec) + ``string frame_id`` (uint32 length with the NUL, the bytes, NUL).
"""
from __future__ import annotations

import struct
from typing import NamedTuple

_LE = b'\x00\x01\x00\x00'         # encapsulation: CDR, little endian
CDR_LE = _LE
NS_PER_S = _NS = 1_000_000_000
_HEAD = {'<': struct.Struct('<iII'), '>': struct.Struct('>iII')}   # sec, nanosec, strlen
_STATE = {'<': struct.Struct('<dddd'), '>': struct.Struct('>dddd')}
_VALVE = {'<': struct.Struct('<diI'), '>': struct.Struct('>diI')}  # voltage, state_stamp
_HEAD_LE = _HEAD['<']
_U32_LE = struct.Struct('<I')
_CLOCK_LE = struct.Struct('<iI')
_STATE_BODY = '4d'        # position, velocity, pressure_cap, pressure_rod
_VALVE_BODY = 'diI'       # voltage, state_stamp (sec, nanosec)
# frame ids of up to this many bytes get a compiled layout (the run id has 22 with its
# NUL); longer ones take the field-group path
_MAX_COMPILED_FRAME = 256
_MAX_TEXTS = 64           # decoded frame ids kept (a few runs' ids; the cache is cleared beyond)
_LAYOUTS: dict[tuple[int, str], struct.Struct] = {}
_TEXTS: dict[bytes, str] = {}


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


def _layout(frame_len: int, body: str) -> struct.Struct:
    """The whole little-endian message as one Struct: encapsulation, stamp (sec, nanosec),
    frame id length and bytes (``frame_len`` with the NUL), zero padding up to the next
    float64 (counted from after the encapsulation), then ``body``."""
    key = (frame_len, body)
    layout = _LAYOUTS.get(key)
    if layout is None:
        layout = struct.Struct(f'<4siII{frame_len}s{-(12 + frame_len) % 8}x{body}')
        if frame_len <= _MAX_COMPILED_FRAME:
            _LAYOUTS[key] = layout
    return layout


def _frame_text(raw: bytes) -> str:
    """A frame id's text from its CDR bytes (with the NUL), decoded once per id."""
    text = _TEXTS.get(raw)
    if text is None:
        text = raw[:-1].decode(errors='replace')
        if len(_TEXTS) >= _MAX_TEXTS:
            _TEXTS.clear()
        _TEXTS[raw] = text
    return text


def state_struct(frame: bytes) -> struct.Struct:
    """The compiled little-endian layout of a whole ``CylinderState`` whose frame id is
    ``frame`` (from :func:`frame_bytes`), for a hot path that packs or unpacks it in one
    call: fields (:data:`CDR_LE`, sec, nanosec, len(frame), frame, position, velocity,
    pressure_cap, pressure_rod); the bytes are those of :func:`pack_state`."""
    return _layout(len(frame), _STATE_BODY)


def command_struct(frame: bytes) -> struct.Struct:
    """As :func:`state_struct`, for a ``ValveCommand``: fields (:data:`CDR_LE`, sec,
    nanosec, len(frame), frame, voltage, state_stamp sec, state_stamp nanosec)."""
    return _layout(len(frame), _VALVE_BODY)


def frame_bytes(frame_id: str) -> bytes:
    """A frame id as CDR string bytes (UTF-8 with its NUL), for the pack functions."""
    return frame_id.encode() + b'\0'


def pack_state(stamp_ns: int, frame: bytes, position: float, velocity: float,
               pressure_cap: float, pressure_rod: float) -> bytes:
    """A ``CylinderState`` as CDR bytes.

    :param frame: the frame id from :func:`frame_bytes`.
    """
    sec, nanosec = divmod(stamp_ns, _NS)
    n = len(frame)
    return _layout(n, _STATE_BODY).pack(_LE, sec, nanosec, n, frame, position, velocity,
                                        pressure_cap, pressure_rod)


def pack_command(stamp_ns: int, frame: bytes, voltage: float, state_stamp_ns: int) -> bytes:
    """A ``ValveCommand`` as CDR bytes (``frame`` from :func:`frame_bytes`)."""
    sec, nanosec = divmod(stamp_ns, _NS)
    answered = (sec, nanosec) if state_stamp_ns == stamp_ns else divmod(state_stamp_ns, _NS)
    n = len(frame)
    return _layout(n, _VALVE_BODY).pack(_LE, sec, nanosec, n, frame, voltage, *answered)


def pack_clock(t_ns: int) -> bytes:
    """A ``rosgraph_msgs/Clock`` (one ``Time``) as CDR bytes [ns]."""
    return _LE + _CLOCK_LE.pack(*divmod(t_ns, _NS))


def _compiled(data: bytes, body: str) -> tuple | None:
    """Every field of a little-endian message through its compiled layout, or None when
    the bytes need the general path (big endian, odd frame length, too short: it
    then says what is wrong)."""
    if len(data) < 16 or data[0] != 0 or data[1] != 1:
        return None
    n = _U32_LE.unpack_from(data, 12)[0]
    if not 0 < n <= _MAX_COMPILED_FRAME:
        return None
    layout = _layout(n, body)
    return layout.unpack_from(data) if len(data) >= layout.size else None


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
    fields = _compiled(data, _STATE_BODY)
    if fields is not None:
        _, sec, nanosec, _, raw, position, velocity, cap, rod = fields
        return State(sec * _NS + nanosec, _frame_text(raw), position, velocity, cap, rod)
    order, stamp, frame_id, at = _unpack_header(data)
    try:
        return State(stamp, frame_id, *_STATE[order].unpack_from(data, at))
    except struct.error:
        raise WireError(f'a CylinderState needs {at + 32} bytes; got {len(data)}') from None


def unpack_command(data: bytes) -> Command:
    """A ``ValveCommand`` from its CDR bytes.

    :raises WireError: bytes too short or not CDR.
    """
    fields = _compiled(data, _VALVE_BODY)
    if fields is not None:
        _, sec, nanosec, _, raw, voltage, answered_sec, answered_nanosec = fields
        return Command(sec * _NS + nanosec, _frame_text(raw), voltage,
                       answered_sec * _NS + answered_nanosec)
    order, stamp, frame_id, at = _unpack_header(data)
    try:
        voltage, sec, nanosec = _VALVE[order].unpack_from(data, at)
    except struct.error:
        raise WireError(f'a ValveCommand needs {at + 16} bytes; got {len(data)}') from None
    return Command(stamp, frame_id, voltage, sec * _NS + nanosec)
