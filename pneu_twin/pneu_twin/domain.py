"""ROS_DOMAIN_ID allocation: one free domain per test session or per parallel trial.

ROS-free: the allocator only claims an exclusive lock file per domain id, so two
processes on this machine never share a domain (with discovery kept on localhost,
only processes on this machine can collide).
"""
from __future__ import annotations

import fcntl
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import IO

# Domain ids that map to valid DDS port ranges on Linux are 0-101; 0 is the default
# every stray ROS process uses, so it is never handed out.
FIRST_DOMAIN_ID = 1
LAST_DOMAIN_ID = 101


@dataclass
class DomainLease:
    """A claimed ``ROS_DOMAIN_ID``; the claim lasts until :meth:`release` or process exit.

    :param domain_id: the claimed id, in [FIRST_DOMAIN_ID, LAST_DOMAIN_ID].
    """

    domain_id: int
    _lock_file: IO[str]

    def release(self) -> None:
        """Give the domain back (closing the file drops the lock)."""
        if not self._lock_file.closed:
            self._lock_file.close()

    def env(self) -> dict[str, str]:
        """Environment variables that isolate a ROS graph in this domain, on localhost."""
        return {
            'ROS_DOMAIN_ID': str(self.domain_id),
            'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        }


def claim_domain(lock_dir: Path | None = None) -> DomainLease:
    """Claim the first ``ROS_DOMAIN_ID`` that no other live process holds.

    :param lock_dir: folder of the lock files (default: the system temp folder).
    :raises RuntimeError: when every id in the range is taken.
    """
    folder = lock_dir or Path(tempfile.gettempdir()) / 'pneu-twin-domains'
    folder.mkdir(parents=True, exist_ok=True)
    start = os.getpid() % (LAST_DOMAIN_ID - FIRST_DOMAIN_ID + 1)
    ids = list(range(FIRST_DOMAIN_ID, LAST_DOMAIN_ID + 1))
    for domain_id in ids[start:] + ids[:start]:
        handle = open(folder / f'domain-{domain_id}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        return DomainLease(domain_id, handle)
    raise RuntimeError(
        f'ROS_DOMAIN_ID: all ids {FIRST_DOMAIN_ID}-{LAST_DOMAIN_ID} are held by other processes')


@dataclass
class DomainChoice:
    """The ROS_DOMAIN_ID of a run (``pneu launch``).

    :param domain_id: the id.
    :param lease: the claim held for the run, or None when the user chose the id.
    :param added_env: variables this run put into ``os.environ`` (taken out again).
    """

    domain_id: int
    lease: DomainLease | None = None
    added_env: tuple[str, ...] = ()

    @property
    def claimed(self) -> bool:
        """Claimed for this run: no other twin can be on it, so no probe is needed."""
        return self.lease is not None

    def release(self) -> None:
        """Give back the claim and the environment it added; idempotent."""
        for key in self.added_env:
            os.environ.pop(key, None)
        if self.lease is not None:
            self.lease.release()


def claim_domain_if_unset(scenario: bool) -> DomainChoice:
    """The ROS_DOMAIN_ID this run uses: a scenario (it ends by itself) claims a free one
    unless the user set one, which is then used as it is.

    :param scenario: the run is a scenario (lock-step, with a setpoint and a duration).
    """
    if scenario and 'ROS_DOMAIN_ID' not in os.environ:
        lease = claim_domain()
        added = {k: v for k, v in lease.env().items() if k not in os.environ}
        os.environ.update(added)
        return DomainChoice(lease.domain_id, lease, tuple(added))
    return DomainChoice(int(os.environ.get('ROS_DOMAIN_ID', '0') or 0))
