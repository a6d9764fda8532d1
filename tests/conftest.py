"""Shared fixtures: every test session gets its own ROS domain, discovery on localhost."""
from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from pneu_twin.domain import DomainLease, claim_domain



@pytest.fixture(scope='session', autouse=True)
def ros_domain() -> Iterator[DomainLease]:
    """Claim a free ``ROS_DOMAIN_ID`` for the session and export it to every child process.

    Set before any test creates an rclpy context, so this process and every node it
    starts share a domain that no other run on the machine uses.
    """
    lease = claim_domain()
    saved = {key: os.environ.get(key) for key in lease.env()}
    os.environ.update(lease.env())
    yield lease
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value
    lease.release()


@pytest.fixture
def run_python():
    """Run a helper script with this interpreter and environment; returns a Popen."""
    def start(script: Path, *args: str, **kwargs) -> subprocess.Popen:
        return subprocess.Popen([sys.executable, str(script), *args], env=os.environ.copy(),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                **kwargs)
    return start
