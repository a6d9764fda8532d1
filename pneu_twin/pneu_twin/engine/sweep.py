"""Run a list of runs through an executor, resuming from a task store; results in run order."""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .executors import Executor
from .store import TaskStore
from .tasks import DEFAULT_BATCH_SIZE, RunOutcome, RunSpec, plan_tasks


@dataclass(frozen=True)
class SweepProgress:
    """Where a sweep is, counted in runs.

    :param done: runs finished (computed now or loaded from the store).
    :param total: runs in the sweep.
    :param resumed: runs loaded from the store (not run now).
    :param tasks_done: tasks finished, of ``tasks_total``.
    """

    done: int
    total: int
    resumed: int
    tasks_done: int
    tasks_total: int


def run_sweep(runs: Sequence[RunSpec], executor: Executor, store: TaskStore | None = None,
              batch_size: int = DEFAULT_BATCH_SIZE,
              on_progress: Callable[[SweepProgress], None] | None = None) -> list[RunOutcome]:
    """Every run's outcome, in the order of ``runs``, whatever order the tasks finish in.

    :param runs: the runs.
    :param executor: where the tasks run (see :mod:`.executors`).
    :param store: resume folder: finished tasks are loaded from it and new ones saved
        to it as they finish (an interrupted sweep keeps what it finished); None: no
        resume.
    :param batch_size: most runs per task.
    :param on_progress: called once before any task runs (with the resumed count)
        and after each task.
    """
    tasks = plan_tasks(runs, batch_size)
    outcomes: list[RunOutcome | None] = [None] * len(runs)
    pending = []
    done_tasks = 0
    for task in tasks:
        stored = store.load(task) if store is not None else None
        if stored is None:
            pending.append(task)
            continue
        done_tasks += 1
        for index, outcome in zip(task.run_indices, stored):
            outcomes[index] = outcome
    resumed = sum(outcome is not None for outcome in outcomes)
    done = resumed

    def report() -> None:
        if on_progress is not None:
            on_progress(SweepProgress(done, len(runs), resumed, done_tasks, len(tasks)))

    report()
    for task, results in executor.run(pending):
        if store is not None:
            store.save(task, results)
        for index, outcome in zip(task.run_indices, results):
            outcomes[index] = outcome
        done += len(results)
        done_tasks += 1
        report()
    missing = [index for index, outcome in enumerate(outcomes) if outcome is None]
    if missing:
        raise RuntimeError(f'runs {missing[:5]} got no result (executor {executor.kind})')
    return outcomes  # type: ignore[return-value]
