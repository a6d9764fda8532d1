"""Where each field of the twin's message types lies in its CDR encoding (XCDR1,
plain, little or big endian), ROS-free: the types, their columns and definitions,
and the byte offsets :mod:`.cdr` reads and writes.

Types (ROS 2 Jazzy definitions):

- ``builtin_interfaces/msg/Time``: ``int32 sec``, ``uint32 nanosec``
- ``std_msgs/msg/Header``: ``Time stamp``, ``string frame_id``
- ``pneu_interfaces/msg/Setpoint``: ``Header header``, ``float64 position``
- ``pneu_interfaces/msg/CylinderState``: ``Header header``, ``float64 position``,
  ``velocity``, ``pressure_cap``, ``pressure_rod``
- ``pneu_interfaces/msg/ValveCommand``: ``Header header``, ``float64 voltage``,
  ``Time state_stamp``
- ``rosgraph_msgs/msg/Clock``: ``Time clock``
- ``pneu_interfaces/msg/RunEnd``: ``Header header``, ``uint64 states_a``, ``states_b``,
  ``unpublished_states``, ``float64 period``, ``Time last_state_a``, ``last_state_b``,
  ``uint8 ended`` (the plant's end-of-run record; its counts are decoded as float64,
  exact below 2**53)

Layout (XCDR1): a 4-byte encapsulation header (``00 01`` little endian, ``00 00`` big
endian, two option bytes), then the fields, each aligned to its own size counted from
the end of the encapsulation header.  A string is a uint32 length (including its NUL)
and the bytes.  So after a Header whose frame_id length field is ``n`` the first
float64 sits at ``4 + align8(12 + n)``.

Byte offsets below are from the start of the serialized message (encapsulation
header included).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from pneu_control.contract import (CLOCK_TYPE, CYLINDER_STATE_TYPE, RUN_END_TYPE,
                                   SETPOINT_TYPE, VALVE_COMMAND_TYPE)

# The codec's names for the contract's message types.
SETPOINT = SETPOINT_TYPE
CYLINDER_STATE = CYLINDER_STATE_TYPE
VALVE_COMMAND = VALVE_COMMAND_TYPE
CLOCK = CLOCK_TYPE
RUN_END = RUN_END_TYPE

# Columns decode_columns() returns per type: times as int64 [ns], the rest float64 in
# the message's SI unit.
COLUMNS: dict[str, tuple[str, ...]] = {
    SETPOINT: ('stamp_ns', 'position'),
    CYLINDER_STATE: ('stamp_ns', 'position', 'velocity', 'pressure_cap', 'pressure_rod'),
    VALVE_COMMAND: ('stamp_ns', 'voltage', 'state_stamp_ns'),
    CLOCK: ('clock_ns',),
    RUN_END: ('stamp_ns', 'states_a', 'states_b', 'unpublished_states', 'period',
              'last_state_a_ns', 'last_state_b_ns', 'ended'),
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
    RUN_END: (('std_msgs/Header', 'header'), ('uint64', 'states_a'), ('uint64', 'states_b'),
              ('uint64', 'unpublished_states'), ('float64', 'period'),
              ('builtin_interfaces/Time', 'last_state_a'),
              ('builtin_interfaces/Time', 'last_state_b'), ('uint8', 'ended')),
}

# float64 fields after the header, in order.
DOUBLES: dict[str, tuple[str, ...]] = {
    SETPOINT: ('position',),
    CYLINDER_STATE: ('position', 'velocity', 'pressure_cap', 'pressure_rod'),
    VALVE_COMMAND: ('voltage',),
}
# RunEnd after its header, from the first 8-aligned offset: (field, struct format,
# offset [bytes]); the Times as their sec/nanosec pairs.
RUN_END_TAIL = (('states_a', 'Q', 0), ('states_b', 'Q', 8), ('unpublished_states', 'Q', 16),
                ('period', 'd', 24), ('last_state_a_sec', 'i', 32),
                ('last_state_a_nanosec', 'I', 36), ('last_state_b_sec', 'i', 40),
                ('last_state_b_nanosec', 'I', 44), ('ended', 'B', 48))
# Bytes after the first float64 offset: the doubles, then ValveCommand's state_stamp;
# RunEnd's fields.
TAIL_BYTES = {SETPOINT: 8, CYLINDER_STATE: 32, VALVE_COMMAND: 16, RUN_END: 49}

ENCAPSULATION_HEADER = 4
STRLEN_OFFSET = 12          # encapsulation header + Time
CLOCK_SIZE = 12             # encapsulation header + Time


class CdrError(ValueError):
    """A payload that is not a valid XCDR1 encoding of the expected type."""


def byte_order(data: bytes | memoryview) -> str:
    """struct/numpy byte-order prefix from the encapsulation header."""
    if len(data) < ENCAPSULATION_HEADER:
        raise CdrError(f'{len(data)} bytes: shorter than the CDR encapsulation header')
    if data[0] != 0 or data[1] not in (0, 1):
        raise CdrError(f'encapsulation {data[0]:02x}{data[1]:02x} is not plain XCDR1 '
                       '(0000 big endian or 0001 little endian)')
    return '<' if data[1] == 1 else '>'


def first_double_offset(strlen: int) -> int:
    """Offset of the first float64 after a Header whose frame_id length field is strlen."""
    end = STRLEN_OFFSET + 4 + strlen - ENCAPSULATION_HEADER   # from the CDR origin
    return ENCAPSULATION_HEADER + (end + 7) // 8 * 8


def check_type(msgtype: str) -> None:
    """Refuse a type the twin's codec does not know (:class:`CdrError`)."""
    if msgtype not in COLUMNS:
        raise CdrError(f'no decoder for {msgtype!r}; known: {", ".join(COLUMNS)}')


@lru_cache(maxsize=256)
def row_dtype(msgtype: str, endian: str, strlen: int, row_bytes: int) -> np.dtype:
    """numpy structured dtype of one message row of ``row_bytes`` bytes."""
    names, formats, offsets = ['sec', 'nanosec'], [endian + 'i4', endian + 'u4'], [4, 8]
    if msgtype == RUN_END:
        start = first_double_offset(strlen)
        names += [name for name, _, _ in RUN_END_TAIL]
        formats += [endian + {'Q': 'u8', 'd': 'f8', 'i': 'i4', 'I': 'u4', 'B': 'u1'}[code]
                    for _, code, _ in RUN_END_TAIL]
        offsets += [start + at for _, _, at in RUN_END_TAIL]
    elif msgtype != CLOCK:
        offset = first_double_offset(strlen)
        for name in DOUBLES[msgtype]:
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

