"""Each pneu_interfaces message crosses DDS to another process and back unchanged."""
from __future__ import annotations

import math
import signal
import subprocess
import time

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402

from pneu_interfaces.msg import CylinderState, Setpoint, ValveCommand  # noqa: E402
from tests.helpers import HELPERS  # noqa: E402

HELPER = HELPERS / 'echo_node.py'


def wait_for_ready(process, timeout_s: float) -> None:
    """Read the helper's stdout up to its 'ready' line (DDS may print before it)."""
    import selectors
    deadline = time.monotonic() + timeout_s
    with selectors.DefaultSelector() as selector:
        selector.register(process.stdout, selectors.EVENT_READ)
        while time.monotonic() < deadline:
            if not selector.select(timeout=max(0.0, deadline - time.monotonic())):
                break
            line = process.stdout.readline()
            if line.strip() == 'ready':
                return
            if not line:    # the helper exited
                break
    process.kill()
    raise AssertionError(f'echo node not ready within {timeout_s} s: {process.communicate()}')


def _samples():
    """One message of each type, every field set to a distinctive value."""
    sp = Setpoint()
    sp.header.stamp.sec, sp.header.stamp.nanosec, sp.header.frame_id = 12, 345_678_901, 'base'
    sp.position = 0.0987654321
    st = CylinderState()
    st.header.stamp.sec, st.header.stamp.nanosec = 3, 1_000_000
    st.position, st.velocity = 0.2718281828, -0.0314159
    st.pressure_cap, st.pressure_rod = 523_456.75, 101_325.125
    vc = ValveCommand()
    vc.header.stamp.sec = 7
    vc.voltage = 7.123456789
    vc.state_stamp.sec, vc.state_stamp.nanosec = 3, 1_000_000
    return [sp, st, vc]


def _fields(msg) -> dict:
    """Flatten a message into {dotted field name: value}."""
    out = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, 'get_fields_and_field_types'):
            out.update({f'{name}.{k}': v for k, v in _fields(value).items()})
        else:
            out[name] = value
    return out


def test_every_message_round_trips_between_processes(run_python):
    echo = run_python(HELPER)
    rclpy.init()
    node = Node('roundtrip_test')
    try:
        wait_for_ready(echo, timeout_s=30.0)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        received: dict[str, object] = {}
        pubs = []
        for msg in _samples():
            name = type(msg).__name__
            pubs.append((node.create_publisher(type(msg), f'/roundtrip/in/{name}', qos), msg))
            node.create_subscription(type(msg), f'/roundtrip/out/{name}',
                                     lambda m, n=name: received.setdefault(n, m), qos)
        deadline = time.monotonic() + 20.0
        next_send = 0.0
        while len(received) < len(pubs) and time.monotonic() < deadline:
            if time.monotonic() >= next_send:   # resend until discovery has matched
                for pub, msg in pubs:
                    if type(msg).__name__ not in received:
                        pub.publish(msg)
                next_send = time.monotonic() + 0.2
            rclpy.spin_once(node, timeout_sec=0.05)
        assert echo.poll() is None, 'echo node died'
        for _, sent in pubs:
            name = type(sent).__name__
            assert name in received, f'{name} did not come back within 20 s'
            got, want = _fields(received[name]), _fields(sent)
            assert got.keys() == want.keys()
            for key, value in want.items():
                if isinstance(value, float):
                    assert math.isclose(got[key], value, rel_tol=0, abs_tol=0), (name, key)
                else:
                    assert got[key] == value, (name, key)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        echo.send_signal(signal.SIGINT)
        try:
            echo.wait(timeout=15)
        except subprocess.TimeoutExpired:   # do not leave it behind; then say so
            echo.kill()
            echo.wait()
            raise AssertionError('echo node ignored SIGINT for 15 s')
