"""The hot path's CDR bytes (pneu_control.wire) against rclpy's own serializer.

The plant and the controllers pack and unpack CylinderState and ValveCommand with
:mod:`pneu_control.wire`; rclpy (the rosidl type support, an independent
implementation) must read what they pack as the same values, and they must read what
rclpy writes.  Frame ids of every length modulo 8 exercise the alignment padding
(whose bytes rclpy leaves unset, so bytes are compared outside it only).
"""
from __future__ import annotations

import math
import random
import struct

import pytest

pytest.importorskip('rclpy')

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from pneu_control import wire  # noqa: E402
from pneu_interfaces.msg import CylinderState, ValveCommand  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

FRAMES = ['', 'a', 'pneu_run:0123456789ab', *('x' * n for n in range(2, 10)), 'é_utf8']
VALUES = [0.0, -0.0, 0.1, -1.3e-3, 6.0e5, 1.0e5, 5e-324, 1.7976931348623157e308,
          math.inf, -math.inf]


def _bits(x: float) -> bytes:
    return struct.pack('<d', x)


def _stamp(sec: int, nanosec: int) -> int:
    return sec * 10**9 + nanosec


@pytest.mark.parametrize('frame_id', FRAMES)
def test_states_read_alike_both_ways(frame_id):
    rng = random.Random(len(frame_id))
    for _ in range(50):
        sec, nanosec = rng.randrange(-2**31, 2**31), rng.randrange(0, 10**9)
        values = [rng.choice(VALUES + [rng.uniform(-1e6, 1e6)]) for _ in range(4)]
        msg = CylinderState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id = frame_id
        msg.position, msg.velocity, msg.pressure_cap, msg.pressure_rod = values
        packed = wire.pack_state(_stamp(sec, nanosec), wire.frame_bytes(frame_id), *values)
        back = deserialize_message(packed, CylinderState)
        assert (back.header.stamp.sec, back.header.stamp.nanosec) == (sec, nanosec)
        assert back.header.frame_id == frame_id
        assert [_bits(v) for v in (back.position, back.velocity, back.pressure_cap,
                                   back.pressure_rod)] == [_bits(v) for v in values]
        ours = wire.unpack_state(serialize_message(msg))
        assert ours.stamp_ns == _stamp(sec, nanosec) and ours.frame_id == frame_id
        assert [_bits(v) for v in ours[2:]] == [_bits(v) for v in values]
        ref = serialize_message(msg)
        assert len(ref) == len(packed)
        assert ref[-32:] == packed[-32:]        # the doubles, after the padding
        assert ref[:16 + len(frame_id.encode()) + 1] == packed[:16 + len(frame_id.encode()) + 1]


@pytest.mark.parametrize('frame_id', FRAMES)
def test_commands_read_alike_both_ways(frame_id):
    rng = random.Random(100 + len(frame_id))
    for _ in range(50):
        sec, nanosec = rng.randrange(0, 2**31), rng.randrange(0, 10**9)
        answered = _stamp(rng.randrange(0, 2**31), rng.randrange(0, 10**9))
        voltage = rng.choice([0.0, 5.0, 10.0, math.nan, rng.uniform(0, 10)])
        packed = wire.pack_command(_stamp(sec, nanosec), wire.frame_bytes(frame_id), voltage,
                                   answered)
        back = deserialize_message(packed, ValveCommand)
        assert (back.header.stamp.sec, back.header.stamp.nanosec) == (sec, nanosec)
        assert back.header.frame_id == frame_id
        assert _bits(back.voltage) == _bits(voltage)
        assert _stamp(back.state_stamp.sec, back.state_stamp.nanosec) == answered
        ours = wire.unpack_command(serialize_message(back))
        assert ours.stamp_ns == _stamp(sec, nanosec) and ours.frame_id == frame_id
        assert _bits(ours.voltage) == _bits(voltage) and ours.state_stamp_ns == answered


def test_clock_bytes_are_rclpys():
    for t_ns in (0, 1, 10_000_000, 4_999_999_999, 2**31 * 10**9 - 1, -1):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 10**9)
        assert wire.pack_clock(t_ns) == serialize_message(msg)
        back = deserialize_message(wire.pack_clock(t_ns), Clock)
        assert back.clock.sec * 10**9 + back.clock.nanosec == t_ns


def test_big_endian_bytes_are_read_too():
    frame = wire.frame_bytes('abc')
    head = b'\x00\x00\x00\x00' + struct.pack('>iII', 7, 9, len(frame)) + frame
    data = head + bytes(-(len(head) - 4) % 8) + struct.pack('>dddd', 0.1, 0.2, 3e5, 1e5)
    assert wire.unpack_state(data) == (7 * 10**9 + 9, 'abc', 0.1, 0.2, 3e5, 1e5)


@pytest.mark.parametrize('data', [b'', b'\x00\x01\x00\x00' + bytes(8),
                                  b'\x00\x01\x00\x00' + struct.pack('<iII', 0, 0, 99) + b'ab',
                                  b'\x07\x01\x00\x00' + bytes(60)])
def test_bytes_that_are_no_state_are_refused(data):
    with pytest.raises(wire.WireError):
        wire.unpack_state(data)
    with pytest.raises(wire.WireError):
        wire.unpack_command(data)
