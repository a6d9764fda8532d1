"""Where tasks run: in this process (no Dask), or as ``dask.distributed`` tasks.

- :class:`InProcessExecutor`: one task after the other in this process; Dask is not
  imported at all.
- :func:`dask_executor`: ``workers=N`` starts a ``LocalCluster`` of N worker
  processes (one thread each: the compiled loop holds the GIL-free CPU anyway, and
  processes keep numba's state apart); ``scheduler=ADDRESS`` connects to an
  existing cluster (``dask scheduler`` plus ``dask worker ADDRESS`` on other
  machines, each with this checkout bootstrapped and ``scripts/env.sh`` sourced).

Each task is submitted with ``retries``: a task that raises (a worker that died of
memory, a lost connection) is run again; a worker process that disappears mid-task
is handled by the scheduler, which hands its tasks to another worker (up to
``distributed.scheduler.allowed-failures`` times).  Only the lost worker's tasks are
redone: finished results are already with the client.
"""
from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol

from .tasks import run_task

DEFAULT_RETRIES = 3
"""Extra attempts of a task that raised, on any worker."""

WORKER_WAIT_S = 60.0
"""How long to wait for the first worker of an existing cluster [s]."""


class EngineError(RuntimeError):
    """The engine cannot run the sweep (no scheduler, no workers, a task that kept failing)."""


class Executor(Protocol):
    """Runs tasks and yields each with its answer, in any order.

    ``function`` is what runs each task: :func:`~.tasks.run_task` for a batch of
    closed-loop runs (the default), :func:`~.jobs.run_job` for study jobs.
    """

    kind: str
    workers: int

    def run(self, tasks: Iterable[Any],
            function: Callable[[Any], Any] = run_task) -> Iterator[tuple[Any, Any]]: ...

    def close(self) -> None: ...


class InProcessExecutor:
    """Tasks one after the other in this process (no Dask)."""

    kind = 'in-process'
    workers = 1

    def run(self, tasks: Iterable[Any],
            function: Callable[[Any], Any] = run_task) -> Iterator[tuple[Any, Any]]:
        for task in tasks:
            yield task, function(task)

    def close(self) -> None:
        pass

    def __enter__(self) -> 'InProcessExecutor':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class DaskExecutor:
    """Tasks as futures on a ``dask.distributed`` client.

    :param client: a connected ``distributed.Client``.
    :param cluster: the ``LocalCluster`` this executor started (closed with it), or None.
    :param kind: ``'local-cluster'`` or ``'scheduler'``.
    :param retries: extra attempts of a task that raised.
    """

    def __init__(self, client: Any, cluster: Any, kind: str,
                 retries: int = DEFAULT_RETRIES) -> None:
        self.client = client
        self.cluster = cluster
        self.kind = kind
        self.retries = retries
        self.workers = len(client.scheduler_info()['workers'])
        self.address = client.scheduler.address

    def run(self, tasks: Iterable[Any],
            function: Callable[[Any], Any] = run_task) -> Iterator[tuple[Any, Any]]:
        from distributed import as_completed

        futures = {self.client.submit(function, task, retries=self.retries, pure=False): task
                   for task in tasks}
        if not futures:
            return
        try:
            for future in as_completed(futures):
                task = futures[future]
                try:
                    outcomes = future.result()
                except Exception as error:   # KilledWorker, a task that kept raising, ...
                    raise EngineError(f'{task.describe()} failed on the cluster: '
                                      f'{type(error).__name__}: {error}') from error
                yield task, outcomes
        finally:
            self.client.cancel(list(futures))

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def __enter__(self) -> 'DaskExecutor':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def dask_executor(workers: int | None = None, scheduler: str | None = None,
                  retries: int = DEFAULT_RETRIES) -> DaskExecutor:
    """A Dask executor: a local cluster of ``workers`` processes, or an existing cluster.

    :param workers: start a ``LocalCluster`` with this many worker processes (>= 1).
    :param scheduler: address of a running scheduler, e.g. ``tcp://10.0.0.5:8786``.
    :param retries: extra attempts of a task that raised.
    :raises ValueError: neither or both of ``workers`` and ``scheduler``.
    :raises EngineError: the scheduler cannot be reached or has no worker.
    """
    if (workers is None) == (scheduler is None):
        raise ValueError('give exactly one of workers and scheduler')
    # Imported here: the in-process path must not pay for (or need) Dask.
    from distributed import Client, LocalCluster

    if workers is not None:
        if workers < 1:
            raise ValueError(f'workers = {workers!r} must be at least 1')
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
        return DaskExecutor(Client(cluster), cluster, 'local-cluster', retries)
    try:
        client = Client(scheduler, timeout='10s')
    except (OSError, TimeoutError, ValueError) as error:
        raise EngineError(f'cannot reach the Dask scheduler at {scheduler}: {error}') from None
    try:
        client.wait_for_workers(1, timeout=WORKER_WAIT_S)
    except TimeoutError:
        client.close()
        raise EngineError(f'the Dask scheduler at {scheduler} has no worker after '
                          f'{WORKER_WAIT_S:.0f} s (start one: dask worker {scheduler})') from None
    return DaskExecutor(client, None, 'scheduler', retries)
