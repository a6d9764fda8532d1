"""CDR (XCDR1, plain, little or big endian) for exactly the twin's message types:
decoding in bulk into columns, and one message at a time both ways.

Why a hand-written decoder: the general decoders (``mcap_ros2``, ``rosbags``) build one
Python object per message, field by field, which costs more than reading the file.
The twin's messages have a fixed layout once the length of ``header.frame_id`` is
known (:mod:`.cdr_layout`), so a batch of payloads of equal length is decoded as one
numpy structured view, straight into columns (the arrays a
:class:`~pneu_twin.run.Run` holds).  It needs no ROS install and knows only these
types; anything else is refused.
"""
from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence

import numpy as np

# The type names and columns are this codec's vocabulary: callers pass them in
# (``cdr.decode_columns(cdr.CYLINDER_STATE, ...)``) and read them out.
from .cdr_layout import (CLOCK, CLOCK_SIZE, COLUMNS, CYLINDER_STATE, DOUBLES,  # noqa: F401
                         ENCAPSULATION_HEADER, RUN_END, RUN_END_TAIL, SETPOINT, STRLEN_OFFSET,
                         TAIL_BYTES, VALVE_COMMAND, CdrError, byte_order, check_type,
                         first_double_offset, row_dtype)

# RunEnd's values as decode_message names them: counts and ``ended`` as int, ``period``
# as float, the Times as ``last_state_a.sec`` and so on.
_RUN_END_PATHS = {name: name.replace('_sec', '.sec').replace('_nanosec', '.nanosec')
                  if name.startswith('last_state') else name for name, _, _ in RUN_END_TAIL}


def serialized_size(msgtype: str, data: bytes | memoryview) -> int:
    """Exact length [bytes] of the encoding that starts ``data``, without trailing padding.

    :raises CdrError: when ``data`` is too short for the type or not XCDR1.
    """
    check_type(msgtype)
    endian = byte_order(data)
    if msgtype == CLOCK:
        size = CLOCK_SIZE
    else:
        if len(data) < STRLEN_OFFSET + 4:
            raise CdrError(f'{msgtype}: {len(data)} bytes, too short for a Header')
        (strlen,) = struct.unpack_from(endian + 'I', data, STRLEN_OFFSET)
        size = first_double_offset(strlen) + TAIL_BYTES[msgtype]
    if len(data) < size:
        raise CdrError(f'{msgtype}: {len(data)} bytes, the encoding needs {size}')
    return size


def _stamp_ns(sec: np.ndarray, nanosec: np.ndarray) -> np.ndarray:
    return sec.astype(np.int64) * 1_000_000_000 + nanosec.astype(np.int64)


def _columns_of_rows(msgtype: str, rows: np.ndarray) -> dict[str, np.ndarray]:
    """Columns (native byte order, contiguous) from a structured array of rows."""
    if msgtype == CLOCK:
        return {'clock_ns': _stamp_ns(rows['sec'], rows['nanosec'])}
    out = {'stamp_ns': _stamp_ns(rows['sec'], rows['nanosec'])}
    if msgtype == RUN_END:
        for name in ('states_a', 'states_b', 'unpublished_states', 'period', 'ended'):
            out[name] = rows[name].astype(np.float64)
        for axis in ('a', 'b'):
            out[f'last_state_{axis}_ns'] = _stamp_ns(rows[f'last_state_{axis}_sec'],
                                                     rows[f'last_state_{axis}_nanosec'])
        return out
    for name in DOUBLES[msgtype]:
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
    check_type(msgtype)
    count, row_bytes = raw.shape
    raw = np.ascontiguousarray(raw)
    if count == 0:
        return {name: np.zeros(0, dtype=np.int64 if name.endswith('_ns') else np.float64)
                for name in COLUMNS[msgtype]}
    if row_bytes < ENCAPSULATION_HEADER:
        raise CdrError(f'{msgtype}: {row_bytes} bytes, shorter than the encapsulation header')
    if np.any(raw[:, 0] != 0) or np.any(raw[:, 1] > 1):
        bad = int(np.flatnonzero((raw[:, 0] != 0) | (raw[:, 1] > 1))[0])
        byte_order(raw[bad, :4].tobytes())  # raises with the offending header
    little = raw[:, 1] == 1
    if msgtype == CLOCK:
        strlens = np.zeros(count, dtype=np.int64)
    else:
        if row_bytes < STRLEN_OFFSET + 4:
            raise CdrError(f'{msgtype}: {row_bytes} bytes, too short for a Header')
        strlen_bytes = np.ascontiguousarray(raw[:, STRLEN_OFFSET:STRLEN_OFFSET + 4])
        strlens = np.where(little, strlen_bytes.view('<u4')[:, 0],
                           strlen_bytes.view('>u4')[:, 0]).astype(np.int64)
    # Usually one group: every message of a topic has the same byte order and frame_id.
    if np.all(little == little[0]) and np.all(strlens == strlens[0]):
        is_little, strlen = bool(little[0]), int(strlens[0])
        _check_fits(msgtype, strlen, row_bytes)
        rows = raw.view(row_dtype(msgtype, '<' if is_little else '>', strlen, row_bytes))[:, 0]
        return _columns_of_rows(msgtype, rows)
    group_key = strlens * 2 + little
    groups = [(bool(key % 2), int(key // 2)) for key in np.unique(group_key)]
    out = {name: np.empty(count, dtype=np.int64 if name.endswith('_ns') else np.float64)
           for name in COLUMNS[msgtype]}
    for is_little, strlen in groups:
        _check_fits(msgtype, strlen, row_bytes)
        select = group_key == strlen * 2 + int(is_little)
        rows = np.ascontiguousarray(raw[select]).view(
            row_dtype(msgtype, '<' if is_little else '>', strlen, row_bytes))[:, 0]
        for name, column in _columns_of_rows(msgtype, rows).items():
            out[name][select] = column
    return out


def _check_fits(msgtype: str, strlen: int, row_bytes: int) -> None:
    if msgtype == CLOCK:
        need = CLOCK_SIZE
    else:
        need = first_double_offset(strlen) + TAIL_BYTES[msgtype]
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
    check_type(msgtype)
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


def _frame_id(data: bytes | memoryview, strlen: int) -> str:
    raw_id = bytes(data[STRLEN_OFFSET + 4:STRLEN_OFFSET + 4 + strlen])
    return raw_id.split(b'\0', 1)[0].decode('utf-8', errors='replace')


def frame_id(msgtype: str, data: bytes | memoryview) -> str | None:
    """``header.frame_id`` of one message (the plant's run id on states and RunEnd);
    None for a type without a Header (Clock).

    :raises CdrError: on an unknown type or a malformed payload.
    """
    serialized_size(msgtype, data)
    if msgtype == CLOCK:
        return None
    (strlen,) = struct.unpack_from(byte_order(data) + 'I', data, STRLEN_OFFSET)
    return _frame_id(data, strlen)


def decode_message(msgtype: str, data: bytes | memoryview) -> dict[str, object]:
    """Decode one message into ``{ROS field path: value}``, frame_id included.

    Field paths are as ROS names them, e.g. ``header.stamp.sec``, ``header.frame_id``,
    ``position``, ``state_stamp.nanosec``, ``clock.sec``.

    :raises CdrError: on an unknown type or a malformed payload.
    """
    size = serialized_size(msgtype, data)
    endian = byte_order(data)
    sec, nanosec = struct.unpack_from(endian + 'iI', data, 4)
    if msgtype == CLOCK:
        return {'clock.sec': sec, 'clock.nanosec': nanosec}
    (strlen,) = struct.unpack_from(endian + 'I', data, STRLEN_OFFSET)
    out: dict[str, object] = {'header.stamp.sec': sec, 'header.stamp.nanosec': nanosec,
                              'header.frame_id': _frame_id(data, strlen)}
    offset = first_double_offset(strlen)
    if msgtype == RUN_END:
        for name, code, at in RUN_END_TAIL:
            (out[_RUN_END_PATHS[name]],) = struct.unpack_from(endian + code, data, offset + at)
        return out
    names = DOUBLES[msgtype]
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
    check_type(msgtype)
    endian = '>' if big_endian else '<'
    head = b'\x00\x00\x00\x00' if big_endian else b'\x00\x01\x00\x00'
    if msgtype == CLOCK:
        return head + struct.pack(endian + 'iI', int(values.get('clock.sec', 0)),
                                  int(values.get('clock.nanosec', 0)))
    frame_id = str(values.get('header.frame_id', '')).encode('utf-8') + b'\0'
    body = head + struct.pack(endian + 'iII', int(values.get('header.stamp.sec', 0)),
                              int(values.get('header.stamp.nanosec', 0)), len(frame_id))
    body += frame_id
    body += b'\0' * (first_double_offset(len(frame_id)) - len(body))
    if msgtype == RUN_END:
        tail = bytearray(TAIL_BYTES[RUN_END])
        for name, code, at in RUN_END_TAIL:
            value = values.get(_RUN_END_PATHS[name], 0)
            struct.pack_into(endian + code, tail, at, float(value) if code == 'd' else int(value))
        return body + bytes(tail)
    names = DOUBLES[msgtype]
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
    check_type(msgtype)
    lengths = {len(np.asarray(v)) for v in columns.values()}
    if len(lengths) > 1:
        raise ValueError(f'columns of unequal length: {sorted(lengths)}')
    count = lengths.pop() if lengths else 0
    template = encode_message(msgtype, {'header.frame_id': frame_id})
    row_bytes = len(template)
    strlen = 0 if msgtype == CLOCK else len(frame_id.encode('utf-8')) + 1
    rows = np.empty((count, row_bytes), dtype=np.uint8)
    rows[:] = np.frombuffer(template, dtype=np.uint8)
    fields = rows.view(row_dtype(msgtype, '<', strlen, row_bytes))[:, 0]

    def put_time(sec: str, nanosec: str, name: str) -> None:
        if name in columns:
            sec_part, nanosec_part = np.divmod(np.asarray(columns[name], dtype=np.int64),
                                               1_000_000_000)
            fields[sec], fields[nanosec] = sec_part, nanosec_part

    put_time('sec', 'nanosec', 'clock_ns' if msgtype == CLOCK else 'stamp_ns')
    for name in DOUBLES.get(msgtype, ()):
        if name in columns:
            fields[name] = np.asarray(columns[name], dtype=np.float64)
    if msgtype == VALVE_COMMAND:
        put_time('state_sec', 'state_nanosec', 'state_stamp_ns')
    if msgtype == RUN_END:
        for name in ('states_a', 'states_b', 'unpublished_states', 'period', 'ended'):
            if name in columns:
                fields[name] = np.asarray(columns[name])
        for axis in ('a', 'b'):
            put_time(f'last_state_{axis}_sec', f'last_state_{axis}_nanosec',
                     f'last_state_{axis}_ns')
    block = rows.tobytes()
    return [block[i:i + row_bytes] for i in range(0, count * row_bytes, row_bytes)]
