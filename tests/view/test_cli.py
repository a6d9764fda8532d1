"""Bad input to the live view: one line naming the field and the range, non-zero exit."""
from __future__ import annotations

import os
import socket
import subprocess
import sys

import pytest

pytest.importorskip('rclpy')
pytestmark = pytest.mark.ros


def run(*args: str, timeout_s: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], env=os.environ.copy(), capture_output=True,
                          text=True, timeout=timeout_s)


def test_launch_refuses_a_port_out_of_range_before_starting():
    done = run('-m', 'pneu_twin.cli', 'launch', '--view', '70000')
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        'pneu launch: error: --view 70000 is outside the allowed range [0, 65535]']
    assert '[plant]' not in done.stdout


def test_launch_refuses_a_port_in_use_before_starting():
    with socket.create_server(('127.0.0.1', 0)) as taken:
        port = taken.getsockname()[1]
        done = run('-m', 'pneu_twin.cli', 'launch', '--view', str(port))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and f'--view {port}: cannot serve on 127.0.0.1:{port}' in lines[0]
    assert '[plant]' not in done.stdout


@pytest.mark.parametrize('param, value, words', [
    ('rate_hz', '0.0', 'rate_hz'), ('rate_hz', '5000.0', 'rate_hz'),
    ('port', '70000', 'port'), ('backlog', '1', 'backlog'), ('preset', 'nope', 'preset')])
def test_view_node_refuses_bad_parameters(param, value, words):
    done = run('-m', 'pneu_twin.view_node', '--ros-args', '-p', f'{param}:={value}')
    assert done.returncode == 1, done.stdout + done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith('view: error:')]
    assert len(errors) == 1 and words in errors[0], done.stderr
