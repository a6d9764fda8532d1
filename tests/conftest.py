"""Shared fixtures: every test session gets its own ROS domain, discovery on localhost.

With pytest-xdist (``-n 2`` in pytest.ini) every worker is a session: each claims its
own domain.  The hooks below apply the suite's sharing rules
(:mod:`tests.helpers.parallel`): grouped work units, and the tests that run alone.
"""
from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from pneu_twin.domain import DomainLease, claim_domain
from tests.helpers import parallel

ALONE_LOCK = pytest.StashKey[parallel.AloneLock]()


def pytest_configure(config: pytest.Config) -> None:
    missing = parallel.missing_files()
    if missing:
        raise pytest.UsageError(f'tests/helpers/parallel.py names missing test files: {missing}')
    run_id = os.environ.get('PYTEST_XDIST_TESTRUNUID')
    if os.environ.get('PYTEST_XDIST_WORKER') and run_id:
        config.stash[ALONE_LOCK] = parallel.AloneLock(run_id)


def pytest_unconfigure(config: pytest.Config) -> None:
    lock = config.stash.get(ALONE_LOCK, None)
    if lock is not None:
        lock.close()


@pytest.hookimpl(tryfirst=True, optionalhook=True)
def pytest_xdist_make_scheduler(config: pytest.Config, log):
    """``--dist loadfile``, with the groups of :mod:`tests.helpers.parallel`."""
    if config.getvalue('dist') == 'loadfile':
        return parallel.make_scheduler(config, log)
    return None


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None):
    """On an xdist worker: hold the run's lock through the test's set-up, call and
    tear-down, exclusive for a test that runs alone, and kept from one such test to the
    next so the other worker waits once for the whole block."""
    lock = item.config.stash.get(ALONE_LOCK, None)
    if lock is None:
        return (yield)
    alone = parallel.runs_alone(item.nodeid)
    if lock.held and lock.exclusive != alone:
        lock.release()
    if not lock.held:
        lock.acquire(exclusive=alone)
    try:
        return (yield)
    finally:
        if not (alone and nextitem is not None and parallel.runs_alone(nextitem.nodeid)):
            lock.release()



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
