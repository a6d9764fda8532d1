"""CDR (XCDR1, plain, little or big endian) for exactly the twin's message types.

Why a hand-written decoder: the general decoders (``mcap_ros2``, ``rosbags``) build one
Python object per message, field by field, which costs more than reading the file.
The twin's messages have a fixed layout once the length of ``header.frame_id`` is
known, so a batch of payloads of equal length is decoded as one numpy structured
view, straight into columns (the arrays a :class:`~pneu_twin.run.Run` holds).  It
needs no ROS install and knows only these types; anything else is refused.

Types (ROS 2 Jazzy definitions):

- ``builtin_interfaces/msg/Time``: ``int32 sec``, ``uint32 nanosec``
- ``std_msgs/msg/Header``: ``Time stamp``, ``string frame_id``
- ``pneu_interfaces/msg/Setpoint``: ``Header header``, ``float64 position``
- ``pneu_interfaces/msg/CylinderState``: ``Header header``, ``float64 position``,
  ``velocity``, ``pressure_cap``, ``pressure_rod``
- ``pneu_interfaces/msg/ValveCommand``: ``Header header``, ``float64 voltage``,
  ``Time state_stamp``
- ``rosgraph_msgs/msg/Clock``: ``Time clock``

Layout (XCDR1): a 4-byte encapsulation header (``00 01`` little endian, ``00 00`` big
endian, two option bytes), then the fields, each aligned to its own size counted from
the end of the encapsulation header.  A string is a uint32 length (including its NUL)
and the bytes.  So after a Header whose frame_id length field is ``n`` the first
float64 sits at ``4 + align8(12 + n)``.

Byte offsets below are from the start of the serialized message (encapsulation
header included).
"""
from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from functools import lru_cache

import numpy as np

SETPOINT = 'pneu_interfaces/msg/Setpoint'
CYLINDER_STATE = 'pneu_interfaces/msg/CylinderState'
VALVE_COMMAND = 'pneu_interfaces/msg/ValveCommand'
CLOCK = 'rosgraph_msgs/msg/Clock'

# Columns decode_columns() returns per type: times as int64 [ns], the rest float64 in
# the message's SI unit.
COLUMNS: dict[str, tuple[str, ...]] = {
    SETPOINT: ('stamp_ns', 'position'),
    CYLINDER_STATE: ('stamp_ns', 'position', 'velocity', 'pressure_cap', 'pressure_rod'),
    VALVE_COMMAND: ('stamp_ns', 'voltage', 'state_stamp_ns'),
    CLOCK: ('clock_ns',),
}

# The definition each decoder assumes: (type, name) of the type's own fields, nested
# types as pkg/Type.  A bag whose schema says otherwise is not decoded with it.
FIELDS: dict[str, tuple[tuple[str, str], ...]] = {
    SETPOINT: (('std_msgs/Header', 'header'), ('float64', 'position')),
    CYLINDER_STATE: (('std_msgs/Header', 'header'), ('float64', 'position'),
                     ('float64', 'velocity'), ('float64', 'pressure_cap'),
                     ('float64', 'pressure_rod')),
    VALVE_COMMAND: (('std_msgs/Header', 'header'), ('float64', 'voltage'),
                    ('builtin_interfaces/Time', 'state_stamp')),
    CLOCK: (('builtin_interfaces/Time', 'clock'),),
}

# float64 fields after the header, in order.
_DOUBLES: dict[str, tuple[str, ...]] = {
    SETPOINT: ('position',),
    CYLINDER_STATE: ('position', 'velocity', 'pressure_cap', 'pressure_rod'),
    VALVE_COMMAND: ('voltage',),
}
# Bytes after the first float64 offset: the doubles, then ValveCommand's state_stamp.
_TAIL_BYTES = {SETPOINT: 8, CYLINDER_STATE: 32, VALVE_COMMAND: 16}

_ENCAPSULATION_HEADER = 4
_STRLEN_OFFSET = 12          # encapsulation header + Time
_CLOCK_SIZE = 12             # encapsulation header + Time


class CdrError(ValueError):
    """A payload that is not a valid XCDR1 encoding of the expected type."""


def _endian(data: bytes | memoryview) -> str:
    """struct/numpy byte-order prefix from the encapsulation header."""
    if len(data) < _ENCAPSULATION_HEADER:
        raise CdrError(f'{len(data)} bytes: shorter than the CDR encapsulation header')
    if data[0] != 0 or data[1] not in (0, 1):
        raise CdrError(f'encapsulation {data[0]:02x}{data[1]:02x} is not plain XCDR1 '
                       '(0000 big endian or 0001 little endian)')
    return '<' if data[1] == 1 else '>'


def _first_double_offset(strlen: int) -> int:
    """Offset of the first float64 after a Header whose frame_id length field is strlen."""
    end = _STRLEN_OFFSET + 4 + strlen - _ENCAPSULATION_HEADER   # from the CDR origin
    return _ENCAPSULATION_HEADER + (end + 7) // 8 * 8


def _check_type(msgtype: str) -> None:
    if msgtype not in COLUMNS:
        raise CdrError(f'no decoder for {msgtype!r}; known: {", ".join(COLUMNS)}')


def serialized_size(msgtype: str, data: bytes | memoryview) -> int:
    """Exact length [bytes] of the encoding that starts ``data``, without trailing padding.

    :raises CdrError: when ``data`` is too short for the type or not XCDR1.
    """
    _check_type(msgtype)
    endian = _endian(data)
    if msgtype == CLOCK:
        size = _CLOCK_SIZE
    else:
        if len(data) < _STRLEN_OFFSET + 4:
            raise CdrError(f'{msgtype}: {len(data)} bytes, too short for a Header')
        (strlen,) = struct.unpack_from(endian + 'I', data, _STRLEN_OFFSET)
        size = _first_double_offset(strlen) + _TAIL_BYTES[msgtype]
    if len(data) < size:
        raise CdrError(f'{msgtype}: {len(data)} bytes, the encoding needs {size}')
    return size


@lru_cache(maxsize=256)
def _row_dtype(msgtype: str, endian: str, strlen: int, row_bytes: int) -> np.dtype:
    """numpy structured dtype of one message row of ``row_bytes`` bytes."""
    names, formats, offsets = ['sec', 'nanosec'], [endian + 'i4', endian + 'u4'], [4, 8]
    if msgtype != CLOCK:
        offset = _first_double_offset(strlen)
        for name in _DOUBLES[msgtype]:
            names.append(name)
            formats.append(endian + 'f8')
            offsets.append(offset)
            offset += 8
        if msgtype == VALVE_COMMAND:
            names += ['state_sec', 'state_nanosec']
            formats += [endian + 'i4', endian + 'u4']
            offsets += [offset, offset + 4]
    return np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                     'itemsize': row_bytes})


def _stamp_ns(sec: np.ndarray, nanosec: np.ndarray) -> np.ndarray:
    return sec.astype(np.int64) * 1_000_000_000 + nanosec.astype(np.int64)


def _columns_of_rows(msgtype: str, rows: np.ndarray) -> dict[str, np.ndarray]:
    """Columns (native byte order, contiguous) from a structured array of rows."""
    if msgtype == CLOCK:
        return {'clock_ns': _stamp_ns(rows['sec'], rows['nanosec'])}
    out = {'stamp_ns': _stamp_ns(rows['sec'], rows['nanosec'])}
    for name in _DOUBLES[msgtype]:
        out[name] = rows[name].astype(np.float64)
    if msgtype == VALVE_COMMAND:
        out['state_stamp_ns'] = _stamp_ns(rows['state_sec'], rows['state_nanosec'])
    return out


def _decode_equal_length(msgtype: str, block: bytes, count: int,
                         row_bytes: int) -> dict[str, np.ndarray]:
    """Decode ``count`` payloads of ``row_bytes`` bytes each, concatenated in ``block``."""
    return decode_rows(msgtype, np.frombuffer(block, dtype=np.uint8).reshape(count, row_bytes))


def decode_rows(msgtype: str, raw: np.ndarray) -> dict[str, np.ndarray]:
    """Decode payloads of equal length given as the rows of a uint8 array.

    :param msgtype: one of the keys of :data:`COLUMNS`.
    :param raw: shape (messages, bytes per message), one payload per row.
    :returns: the columns, as :func:`decode_columns`.
    :raises CdrError: on a malformed payload.
    """
    _check_type(msgtype)
    count, row_bytes = raw.shape
    raw = np.ascontiguousarray(raw)
    if count == 0:
        return {name: np.zeros(0, dtype=np.int64 if name.endswith('_ns') else np.float64)
                for name in COLUMNS[msgtype]}
    if row_bytes < _ENCAPSULATION_HEADER:
        raise CdrError(f'{msgtype}: {row_bytes} bytes, shorter than the encapsulation header')
    if np.any(raw[:, 0] != 0) or np.any(raw[:, 1] > 1):
        bad = int(np.flatnonzero((raw[:, 0] != 0) | (raw[:, 1] > 1))[0])
        _endian(raw[bad, :4].tobytes())  # raises with the offending header
    little = raw[:, 1] == 1
    if msgtype == CLOCK:
        strlens = np.zeros(count, dtype=np.int64)
    else:
        if row_bytes < _STRLEN_OFFSET + 4:
            raise CdrError(f'{msgtype}: {row_bytes} bytes, too short for a Header')
        strlen_bytes = np.ascontiguousarray(raw[:, _STRLEN_OFFSET:_STRLEN_OFFSET + 4])
        strlens = np.where(little, strlen_bytes.view('<u4')[:, 0],
                           strlen_bytes.view('>u4')[:, 0]).astype(np.int64)
    # Usually one group: every message of a topic has the same byte order and frame_id.
    if np.all(little == little[0]) and np.all(strlens == strlens[0]):
        is_little, strlen = bool(little[0]), int(strlens[0])
        _check_fits(msgtype, strlen, row_bytes)
        rows = raw.view(_row_dtype(msgtype, '<' if is_little else '>', strlen, row_bytes))[:, 0]
        return _columns_of_rows(msgtype, rows)
    group_key = strlens * 2 + little
    groups = [(bool(key % 2), int(key // 2)) for key in np.unique(group_key)]
    out = {name: np.empty(count, dtype=np.int64 if name.endswith('_ns') else np.float64)
           for name in COLUMNS[msgtype]}
    for is_little, strlen in groups:
        _check_fits(msgtype, strlen, row_bytes)
        select = group_key == strlen * 2 + int(is_little)
        rows = np.ascontiguousarray(raw[select]).view(
            _row_dtype(msgtype, '<' if is_little else '>', strlen, row_bytes))[:, 0]
        for name, column in _columns_of_rows(msgtype, rows).items():
            out[name][select] = column
    return out


def _check_fits(msgtype: str, strlen: int, row_bytes: int) -> None:
    if msgtype == CLOCK:
        need = _CLOCK_SIZE
    else:
        need = _first_double_offset(strlen) + _TAIL_BYTES[msgtype]
    if row_bytes < need:
        raise CdrError(f'{msgtype}: {row_bytes} bytes, the encoding needs {need} '
                       f'(frame_id length field {strlen})')


def decode_columns(msgtype: str, payloads: Sequence[bytes]) -> dict[str, np.ndarray]:
    """Decode a batch of serialized messages of one type into columns.

    Trailing padding after a message is ignored.  ``header.frame_id`` is not returned
    (use :func:`decode_message` for it).

    :param msgtype: one of the keys of :data:`COLUMNS`, e.g.
        ``'pneu_interfaces/msg/CylinderState'``.
    :param payloads: the CDR bytes of each message.
    :returns: ``{column: array}`` in payload order, names as in :data:`COLUMNS`: times
        (``stamp_ns``, ``state_stamp_ns``, ``clock_ns``) int64 [ns]; ``position`` [m],
        ``velocity`` [m/s], ``pressure_cap``/``pressure_rod`` [Pa], ``voltage`` [V]
        as float64.
    :raises CdrError: on an unknown type or a malformed payload.
    """
    _check_type(msgtype)
    count = len(payloads)
    if count == 0:
        return {name: np.zeros(0, dtype=np.int64 if name.endswith('_ns') else np.float64)
                for name in COLUMNS[msgtype]}
    lengths = np.fromiter(map(len, payloads), dtype=np.int64, count=count)
    first = int(lengths[0])
    if np.all(lengths == first):
        return _decode_equal_length(msgtype, b''.join(payloads), count, first)
    out = {name: np.empty(count, dtype=np.int64 if name.endswith('_ns') else np.float64)
           for name in COLUMNS[msgtype]}
    for row_bytes in np.unique(lengths):
        index = np.flatnonzero(lengths == row_bytes)
        block = b''.join([payloads[i] for i in index])
        for name, column in _decode_equal_length(msgtype, block, len(index),
                                                 int(row_bytes)).items():
            out[name][index] = column
    return out


def decode_message(msgtype: str, data: bytes | memoryview) -> dict[str, object]:
    """Decode one message into ``{ROS field path: value}``, frame_id included.

    Field paths are as ROS names them, e.g. ``header.stamp.sec``, ``header.frame_id``,
    ``position``, ``state_stamp.nanosec``, ``clock.sec``.

    :raises CdrError: on an unknown type or a malformed payload.
    """
    size = serialized_size(msgtype, data)
    endian = _endian(data)
    sec, nanosec = struct.unpack_from(endian + 'iI', data, 4)
    if msgtype == CLOCK:
        return {'clock.sec': sec, 'clock.nanosec': nanosec}
    (strlen,) = struct.unpack_from(endian + 'I', data, _STRLEN_OFFSET)
    raw_id = bytes(data[_STRLEN_OFFSET + 4:_STRLEN_OFFSET + 4 + strlen])
    out: dict[str, object] = {'header.stamp.sec': sec, 'header.stamp.nanosec': nanosec,
                              'header.frame_id': raw_id.split(b'\0', 1)[0].decode('utf-8')}
    offset = _first_double_offset(strlen)
    names = _DOUBLES[msgtype]
    out.update(zip(names, struct.unpack_from(endian + 'd' * len(names), data, offset)))
    if msgtype == VALVE_COMMAND:
        state_sec, state_nanosec = struct.unpack_from(endian + 'iI', data, offset + 8)
        out['state_stamp.sec'], out['state_stamp.nanosec'] = state_sec, state_nanosec
    assert size <= len(data)
    return out


def encode_message(msgtype: str, values: Mapping[str, object], *,
                   big_endian: bool = False) -> bytes:
    """Encode one message from ``{ROS field path: value}`` (missing fields are 0 / '').

    The inverse of :func:`decode_message`; padding bytes are zero and there is no
    trailing padding.  Used to write synthetic bags and by the tests.
    """
    _check_type(msgtype)
    endian = '>' if big_endian else '<'
    head = b'\x00\x00\x00\x00' if big_endian else b'\x00\x01\x00\x00'
    if msgtype == CLOCK:
        return head + struct.pack(endian + 'iI', int(values.get('clock.sec', 0)),
                                  int(values.get('clock.nanosec', 0)))
    frame_id = str(values.get('header.frame_id', '')).encode('utf-8') + b'\0'
    body = head + struct.pack(endian + 'iII', int(values.get('header.stamp.sec', 0)),
                              int(values.get('header.stamp.nanosec', 0)), len(frame_id))
    body += frame_id
    body += b'\0' * (_first_double_offset(len(frame_id)) - len(body))
    names = _DOUBLES[msgtype]
    body += struct.pack(endian + 'd' * len(names), *(float(values.get(n, 0.0)) for n in names))
    if msgtype == VALVE_COMMAND:
        body += struct.pack(endian + 'iI', int(values.get('state_stamp.sec', 0)),
                            int(values.get('state_stamp.nanosec', 0)))
    return body


def encode_columns(msgtype: str, columns: Mapping[str, np.ndarray], *,
                   frame_id: str = '') -> list[bytes]:
    """Encode many messages at once (little endian), the inverse of :func:`decode_columns`.

    :param msgtype: one of the keys of :data:`COLUMNS`.
    :param columns: the arrays :func:`decode_columns` returns (all of equal length;
        missing columns are zero).
    :param frame_id: ``header.frame_id`` of every message.
    :returns: one ``bytes`` per message.
    """
    _check_type(msgtype)
    lengths = {len(np.asarray(v)) for v in columns.values()}
    if len(lengths) > 1:
        raise ValueError(f'columns of unequal length: {sorted(lengths)}')
    count = lengths.pop() if lengths else 0
    template = encode_message(msgtype, {'header.frame_id': frame_id})
    row_bytes = len(template)
    strlen = 0 if msgtype == CLOCK else len(frame_id.encode('utf-8')) + 1
    rows = np.empty((count, row_bytes), dtype=np.uint8)
    rows[:] = np.frombuffer(template, dtype=np.uint8)
    fields = rows.view(_row_dtype(msgtype, '<', strlen, row_bytes))[:, 0]

    def put_time(sec: str, nanosec: str, name: str) -> None:
        if name in columns:
            sec_part, nanosec_part = np.divmod(np.asarray(columns[name], dtype=np.int64),
                                               1_000_000_000)
            fields[sec], fields[nanosec] = sec_part, nanosec_part

    put_time('sec', 'nanosec', 'clock_ns' if msgtype == CLOCK else 'stamp_ns')
    for name in _DOUBLES.get(msgtype, ()):
        if name in columns:
            fields[name] = np.asarray(columns[name], dtype=np.float64)
    if msgtype == VALVE_COMMAND:
        put_time('state_sec', 'state_nanosec', 'state_stamp_ns')
    block = rows.tobytes()
    return [block[i:i + row_bytes] for i in range(0, count * row_bytes, row_bytes)]
