"""The suite's own sharing rules (tests/helpers/parallel.py): the run-alone lock and the
work units the xdist scheduler is given.

Two :class:`AloneLock` objects open the files separately, so their ``flock`` locks
conflict exactly as two worker processes' do (a lock belongs to an open file).
"""
from __future__ import annotations

import threading
import uuid

from tests.helpers import parallel

WAIT_S = 10.0   # far beyond a thread start, even on a starved machine


def locks(count: int) -> list[parallel.AloneLock]:
    run_id = f'test-{uuid.uuid4().hex}'
    return [parallel.AloneLock(run_id) for _ in range(count)]


def acquire_in_thread(lock: parallel.AloneLock, exclusive: bool) -> threading.Event:
    done = threading.Event()

    def take() -> None:
        lock.acquire(exclusive)
        done.set()
    threading.Thread(target=take, daemon=True).start()
    return done


def test_readers_share_and_a_writer_waits_for_them():
    first, second, writer = locks(3)
    first.acquire(exclusive=False)
    assert acquire_in_thread(second, exclusive=False).wait(WAIT_S)   # two readers at once
    got = acquire_in_thread(writer, exclusive=True)
    assert not got.wait(0.3)
    first.release()
    assert not got.wait(0.3)          # one reader still in
    second.release()
    assert got.wait(WAIT_S)
    for lock in (first, second, writer):
        lock.close()


def test_a_waiting_writer_keeps_new_readers_out_until_it_is_done():
    reader, writer, late = locks(3)
    reader.acquire(exclusive=False)
    wrote = acquire_in_thread(writer, exclusive=True)
    assert not wrote.wait(0.3)
    read = acquire_in_thread(late, exclusive=False)
    assert not read.wait(0.3)         # the writer holds the gate
    reader.release()
    assert wrote.wait(WAIT_S)
    assert not read.wait(0.3)         # still alone
    writer.release()
    assert read.wait(WAIT_S)
    for lock in (reader, writer, late):
        lock.close()
    assert not any(path.exists() for path in reader.paths)


def test_groups_are_single_work_units_and_every_named_file_exists():
    assert parallel.missing_files() == []
    alone = [parallel.scope_of(f'{path}::test_x[1]') for path in parallel.ALONE]
    assert set(alone) == {parallel.ALONE_SCOPE}
    assert parallel.runs_alone('tests/graph/test_realtime.py::test_x')
    assert not parallel.runs_alone('tests/graph/test_lockstep.py::test_x')
    for name, files in parallel.TOGETHER.items():
        assert {parallel.scope_of(f'{path}::test_y') for path in files} == {name}
    assert parallel.scope_of('tests/model/test_physics.py::test_z') == 'tests/model/test_physics.py'
