"""Closed-loop batches split over forked worker processes, for a fit run in this process.

A calibration spends nearly all its time in
:func:`~pneu_twin.model.closed_loop.simulate_batch`, whose compiled loop runs the sets
of a batch one after the other and holds the GIL.  Every set is independent of the
others (its own state, parameters and outputs), so a batch cut into contiguous chunks
and simulated in several processes gives the same results to the bit, in the same
order, only sooner.

:func:`simulation_pool` opens the pool for the duration of a fit (``with`` block);
while it is open, :func:`simulate_sets` uses it, otherwise it is ``simulate_batch``
itself.  Workers are forked (Linux), after the compiled loop is loaded in the parent,
so they start in milliseconds without compiling or reading numba's cache.  Where fork
is not available, or with one job, nothing changes: the batch runs here.
"""
from __future__ import annotations

import multiprocessing
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

import numpy as np

from ..model.closed_loop import SimulationResult, StepScenario, simulate, simulate_batch
from ..model.params import PlantParams

_active: list[tuple[ProcessPoolExecutor, int]] = []
# CPU seconds the pool's workers spent on the jobs that came back (a benchmark's figure)
_worker_cpu_s = [0.0]


@contextmanager
def simulation_pool(jobs: int, warm_up: PlantParams | None = None) -> Iterator[int]:
    """Run the batches of :func:`simulate_sets` on ``jobs`` forked processes meanwhile.

    :param jobs: worker processes, >= 1 (1: no pool, batches run in this process).
    :param warm_up: a parameter set simulated for one control period before forking,
        so that the workers inherit the loaded compiled loop (None: no warm-up).
    :returns: (as the ``with`` target) the number of processes batches run on.
    """
    if jobs < 1:
        raise ValueError(f'jobs = {jobs!r}: need >= 1')
    if jobs == 1 or 'fork' not in multiprocessing.get_all_start_methods():
        yield 1
        return
    if warm_up is not None:
        simulate(warm_up, StepScenario(setpoint_m=0.0, duration_s=1e-3))
    pool = ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context('fork'))
    _active.append((pool, jobs))
    try:
        yield jobs
    finally:
        _active.remove((pool, jobs))
        pool.shutdown(wait=True, cancel_futures=True)


def cpu_time_s() -> float:
    """CPU seconds [s] of this process plus those its pools' workers spent on the jobs
    returned so far (the workers' own clocks, measured around each job)."""
    return time.process_time() + _worker_cpu_s[0]


def _timed(function: Any, *args: Any) -> tuple[Any, float]:
    """``function(*args)`` in a worker, with the worker's CPU seconds it took [s]."""
    began = time.process_time()
    out = function(*args)
    return out, time.process_time() - began


def _gather(futures: Sequence[Any]) -> list[Any]:
    """The timed jobs' answers, concatenated in job order; their CPU time counted."""
    out: list[Any] = []
    for future in futures:
        answer, cpu_s = future.result()
        _worker_cpu_s[0] += cpu_s
        out.extend(answer)
    return out


def pool_is_open() -> bool:
    """True inside a :func:`simulation_pool` of more than one process."""
    return bool(_active)


# Chunks per process: a batch is cut finer than one chunk per process so that a
# process done with cheap runs takes the next chunk (runs differ in cost several-fold).
CHUNKS_PER_JOB = 4


def _chunks(count: int, parts: int) -> list[tuple[int, int]]:
    """``parts`` contiguous (start, stop) ranges covering ``range(count)``, sizes within 1."""
    size, extra = divmod(count, parts)
    bounds, start = [], 0
    for part in range(parts):
        stop = start + size + (1 if part < extra else 0)
        bounds.append((start, stop))
        start = stop
    return bounds


def simulate_sets(param_sets: Sequence[PlantParams],
                  scenario: StepScenario) -> list[SimulationResult]:
    """``simulate_batch(param_sets, scenario)``, on the open pool's processes when there is
    one (same results, same order).

    :raises ValueError: as ``simulate_batch`` (a setpoint a set cannot reach).
    """
    return submit_sets(param_sets, scenario)()


def submit_sets(param_sets: Sequence[PlantParams],
                scenario: StepScenario) -> Callable[[], list[SimulationResult]]:
    """:func:`simulate_sets`, started now on the open pool (queued behind the jobs
    already there, ahead of later ones); the returned function waits for the results.
    Without a pool the batch runs when that function is called."""
    sets = list(param_sets)
    if not _active or len(sets) < 2:
        return lambda: simulate_batch(sets, scenario)
    pool, jobs = _active[-1]
    parts = _chunks(len(sets), min(CHUNKS_PER_JOB * jobs, len(sets)))
    futures = [pool.submit(_timed, simulate_batch, sets[a:b], scenario) for a, b in parts]
    return lambda: _gather(futures)


def _observed_residuals(param_sets: list[PlantParams], scenario: StepScenario,
                        observations: list[Any]) -> list[np.ndarray]:
    return [observation.residuals(result) for observation, result
            in zip(observations, simulate_batch(param_sets, scenario))]


def residuals_of_sets(param_sets: Sequence[PlantParams], scenario: StepScenario,
                      observations: Sequence[Any]) -> list[np.ndarray]:
    """Each set's ``observation.residuals`` of its run, the runs on the open pool.

    The residuals are taken in the worker that ran the set, so only they come back
    (a table's one number per set instead of a 5 s run's arrays); the same numbers
    as taking them here.

    :param observations: one per set, with a ``residuals(result)`` method.
    """
    if not _active:
        return _observed_residuals(list(param_sets), scenario, list(observations))
    pool, jobs = _active[-1]
    parts = _chunks(len(param_sets), min(CHUNKS_PER_JOB * jobs, len(param_sets)))
    return _gather([pool.submit(_timed, _observed_residuals, list(param_sets[a:b]), scenario,
                                list(observations[a:b])) for a, b in parts])
