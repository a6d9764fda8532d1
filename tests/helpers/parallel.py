"""How the suite shares the two cores (pytest-xdist, ``-n 2 --dist loadfile``): ROS-free.

Each pytest worker is its own process with its own ``ROS_DOMAIN_ID`` (the session
fixture ``ros_domain``), so two graphs on two workers never see each other.  What
the workers must not share is decided here, in one table:

* :data:`TOGETHER`: files that must run on one worker, one after the other, because
  they share a package-scoped fixture that is costly to build twice (the study
  area's 2-worker Dask cluster: two of them would put four Dask workers on two cores).
* :data:`ALONE`: files whose tests measure real-time behaviour or load the machine
  themselves (two busy loops); they were designed for a machine with nothing else of
  the suite running, so while one of them runs, the other worker waits
  (:class:`AloneLock`).  They run one after the other on one worker, so the other
  worker waits once, not once per test.

With ``-n 0`` (one process, as ``--pdb`` needs) nothing here is used.
"""
from __future__ import annotations

import fcntl
import tempfile
from pathlib import Path
from typing import IO

from tests.helpers import REPO

# scope name -> the test files (relative to the repository) kept on one worker
TOGETHER: dict[str, tuple[str, ...]] = {
    'study-dask-cluster': ('tests/study/test_robust_engine.py',
                           'tests/study/test_engine_studies.py'),
}

# real time against the wall clock, command timeouts, or two busy loops of their own
ALONE: tuple[str, ...] = (
    'tests/graph/test_realtime.py',          # publication lag and timeout figures
    'tests/graph/test_realtime_session.py',  # a real-time session, one clock throughout
    'tests/graph/test_timeout.py',           # no command timeout beside two busy loops
    'tests/graph/test_setpoint_delivery.py',  # setpoints under its own two busy loops
    'tests/graph/test_shutdown.py',          # a real-time graph stopped by a signal
    'tests/view/test_graph.py',              # real-time view: no valve timeout with clients
    # a real-time graph and a plant started by hand: 27 s alone beside two busy loops,
    # 97 s beside the other worker at load 10, and past its 120 s limit at load 12-17
    'tests/graph/test_conflict.py',
    # every node gone within 5 s of the launcher's end: a wall-clock bound on the stop path
    # (the plant's flush, its end-of-run record, the recorder's drain); failed once at load 10-12
    'tests/graph/test_orphans.py',
)
ALONE_SCOPE = 'alone'


def file_of(nodeid: str) -> str:
    """The test file of a pytest node id (``tests/x/test_y.py::test_z[1]`` -> the path)."""
    return nodeid.split('::', 1)[0]


def scope_of(nodeid: str) -> str:
    """The xdist work unit of a node id: its named group, else its file."""
    path = file_of(nodeid)
    if path in ALONE:
        return ALONE_SCOPE
    for name, files in TOGETHER.items():
        if path in files:
            return name
    return path


def runs_alone(nodeid: str) -> bool:
    """True when no other test may run beside this one."""
    return file_of(nodeid) in ALONE


def missing_files() -> list[str]:
    """Files named in the tables that do not exist (a renamed test file would otherwise
    silently lose its grouping)."""
    named = list(ALONE) + [f for files in TOGETHER.values() for f in files]
    return [f for f in named if not (REPO / f).is_file()]


def make_scheduler(config, log):
    """xdist's ``loadfile`` scheduler, with the groups above as single work units."""
    from xdist.scheduler import LoadFileScheduling

    class GroupedFileScheduling(LoadFileScheduling):
        def _split_scope(self, nodeid: str) -> str:
            return scope_of(nodeid)

    return GroupedFileScheduling(config, log)


class AloneLock:
    """A readers-writer lock between the workers of one run (``flock`` on two files).

    Every test holds it shared; a test of :data:`ALONE` holds it exclusive.  A writer
    first takes the gate and keeps it while it waits, so a worker that starts test
    after test cannot keep it out (readers pass the gate only on their way in).

    :param run_id: the xdist run's id (``PYTEST_XDIST_TESTRUNUID``), same in every worker.
    """

    def __init__(self, run_id: str) -> None:
        folder = Path(tempfile.gettempdir()) / 'pneu-twin-xdist'
        folder.mkdir(parents=True, exist_ok=True)
        self.paths = (folder / f'{run_id}.gate', folder / f'{run_id}.lock')
        self._gate: IO[str] = open(self.paths[0], 'a')
        self._lock: IO[str] = open(self.paths[1], 'a')
        self.exclusive = False
        self.held = False

    def acquire(self, exclusive: bool) -> None:
        """Block until this worker may run a test (alone when ``exclusive``)."""
        fcntl.flock(self._gate, fcntl.LOCK_EX)
        if exclusive:
            fcntl.flock(self._lock, fcntl.LOCK_EX)   # the gate stays closed while alone
        else:
            fcntl.flock(self._lock, fcntl.LOCK_SH)
            fcntl.flock(self._gate, fcntl.LOCK_UN)
        self.exclusive, self.held = exclusive, True

    def release(self) -> None:
        """Let the other worker go on."""
        if self.held:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            if self.exclusive:
                fcntl.flock(self._gate, fcntl.LOCK_UN)
        self.exclusive = self.held = False

    def close(self) -> None:
        """Release, close and remove the files.  Safe while the other worker still runs:
        both opened them at start-up (before collection, so before any test), and a
        lock lives on an open file, not on its name."""
        self.release()
        self._gate.close()
        self._lock.close()
        for path in self.paths:
            path.unlink(missing_ok=True)
