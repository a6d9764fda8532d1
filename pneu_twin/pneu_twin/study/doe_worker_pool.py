"""The study's trials share one graph worker (:mod:`.doe_workers`): the pool that lends
it to their threads, slot by slot, and replaces it when it died (ROS-free)."""
from __future__ import annotations

import queue
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from .doe_workers import PIPELINE_DEPTH, GraphWorker


class WorkerPool:
    """The worker for trials, with ``lanes`` graphs stepping at once (the study's
    jobs), started on demand (or ahead, with :meth:`prestart`) and reused trial after
    trial, lent to up to ``lanes * depth`` trials at once (:data:`PIPELINE_DEPTH`
    per lane).  A worker that died is replaced by a fresh one.  Thread-safe."""

    def __init__(self, lanes: int, depth: int = PIPELINE_DEPTH) -> None:
        if lanes < 1:
            raise ValueError(f'lanes = {lanes!r} must be >= 1')
        if depth < 1:
            raise ValueError(f'depth = {depth!r} must be >= 1')
        self.lanes = lanes
        self.slots = lanes * depth
        self._idle: queue.SimpleQueue[GraphWorker] = queue.SimpleQueue()   # one per free slot
        self._all: list[GraphWorker] = []
        self._lock = threading.Lock()
        self._closed = False

    def prestart(self, trials: int) -> None:
        """Start the worker now if there are ``trials`` (> 0) to run and none is
        running, so its start-up overlaps the caller's."""
        with self._lock:
            if trials > 0 and not self._all:
                self._start(free_slots=self.slots)

    @contextmanager
    def worker(self) -> Iterator[GraphWorker]:
        """A worker with a free slot (a new one when none has), the slot back to the
        pool afterwards if the worker is still usable.  One new worker however many
        trials find the last one dead at once: the look and the start are one step
        under the lock.  Workers are stopped outside it (that can take seconds)."""
        stale: list[GraphWorker] = []
        with self._lock:
            worker = self._take_usable(stale)
            if worker is None:     # none started yet, or the last one died or stops
                worker = self._start(free_slots=self.slots - 1)   # one slot is this one
        for old in stale:
            old.stop()
        try:
            yield worker
        finally:
            with self._lock:
                keep = worker.usable and not self._closed
                if keep:
                    self._idle.put(worker)
                else:
                    self._forget(worker)
            if not keep:
                worker.stop()

    def _start(self, free_slots: int) -> GraphWorker:
        """(Under the lock.) A new worker in the pool, ``free_slots`` of its slots queued."""
        worker = GraphWorker(self.lanes)
        self._all.append(worker)
        for _ in range(free_slots):
            self._idle.put(worker)
        return worker

    def _forget(self, worker: GraphWorker) -> None:
        """(Under the lock.) Drop a dead, stopping or unwanted worker from the pool; its
        other slots may still be queued, and are dropped as they are taken."""
        if worker in self._all:
            self._all.remove(worker)

    def _take_usable(self, stale: list[GraphWorker]) -> GraphWorker | None:
        """(Under the lock.) A queued slot of a usable worker, or None; the slots of
        others are dropped and their workers added to ``stale`` (to be stopped)."""
        while True:
            try:
                worker = self._idle.get_nowait()
            except queue.Empty:
                return None
            if worker.usable:
                return worker
            self._forget(worker)
            stale.append(worker)

    def interrupt(self) -> None:
        """Stop every worker's graphs now (:meth:`GraphWorker.interrupt`), not waiting."""
        with self._lock:
            workers = list(self._all)
        for worker in workers:
            worker.interrupt()

    def close(self) -> None:
        """End every worker (idle ones by closing their input), all told first and
        then waited for, so they end together."""
        with self._lock:
            self._closed = True
            workers, self._all = self._all, []
        for worker in workers:
            worker.end_input()
        for worker in workers:
            worker.join()

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
