"""The sweep engine: many closed-loop runs, batched into tasks, run in-process or on Dask.

A general API for every study that needs settling times of many parameter sets
(``pneu robust`` today; the fidelity study, calibration starts and the factorial
check can hand it their runs the same way):

1. describe each run as a :class:`~.tasks.RunSpec` (a plain parameter dict, the
   step scenario and the settling band);
2. pick an executor: :class:`~.executors.InProcessExecutor` (no Dask imported),
   or :func:`~.executors.dask_executor` with ``workers=N`` (a local cluster of N
   processes) or ``scheduler='tcp://host:8786'`` (an existing cluster);
3. call :func:`~.sweep.run_sweep` with an optional resume folder and progress
   callback; it returns one :class:`~.tasks.RunOutcome` per run, in run order.

Runs are grouped into tasks by :func:`~.tasks.plan_tasks` (runs sharing a scenario,
at most ``batch_size`` per task, in run order), and every task is one call of the
compiled batch ``simulate_batch``: the batching and the compiled function are the
same whatever the executor and the worker count, so the results are identical to
the bit.  Finished tasks are stored in the resume folder as ``<sha256>.json``,
keyed by the task's inputs and the model code (:func:`~.tasks.code_fingerprint`).

Study work that is not one batch of runs (a fidelity reading with its fit, a
calibration's local fit from one start) goes through the same executors as
:class:`~.jobs.Job` lists: :func:`~.jobs.run_jobs` returns their JSON answers in
order, resuming from a :class:`~.jobs.JobStore`.

The names below are loaded on first use (PEP 562), so ``import pneu_twin.engine``
imports neither numba nor Dask.
"""
from __future__ import annotations

from importlib import import_module
from typing import Any

_SUBMODULE_OF: dict[str, str] = {
    'RunSpec': 'tasks', 'RunOutcome': 'tasks', 'Task': 'tasks', 'plan_tasks': 'tasks',
    'run_task': 'tasks', 'code_fingerprint': 'tasks', 'DEFAULT_BATCH_SIZE': 'tasks',
    'TaskStore': 'store',
    'Executor': 'executors', 'InProcessExecutor': 'executors', 'dask_executor': 'executors',
    'EngineError': 'executors',
    'run_sweep': 'sweep', 'SweepProgress': 'sweep',
    'Job': 'jobs', 'JobStore': 'jobs', 'JobProgress': 'jobs', 'make_jobs': 'jobs',
    'run_job': 'jobs', 'run_jobs': 'jobs', 'package_fingerprint': 'jobs',
}

__all__ = sorted(_SUBMODULE_OF)


def __getattr__(name: str) -> Any:
    if name not in _SUBMODULE_OF:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(import_module(f'.{_SUBMODULE_OF[name]}', __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_SUBMODULE_OF))
