"""The graph executor: each run of a task through the composed ROS graph (``--graph``).

Every run is one lock-step ``pneu launch --sim-time`` of the whole graph (plant,
controllers, splitter, recorder), recorded and analysed from its bag by the runner
of ``pneu doe`` (:func:`pneu_twin.study.doe_runner.run_trials`: its own ROS domain
per run, up to ``jobs`` graphs at once, a bag with lost samples recorded again).
Lock-step runs equal the offline closed loop sample for sample, so a sweep through
the graph gives the offline sweep's positions to the bit and its settling times to
the nanosecond (the bag's stamps are integer nanoseconds, 0.568 s, where the offline
loop's times are k x period, 0.5680000000000001 s), at several seconds of wall time
per run instead of a tenth.  Its task results are kept apart (``store_name``), so an
offline resume never answers for a graph run or the other way round.

The bag is analysed with the 2 % band (the runner's); other bands are refused.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from .executors import EngineError
from .tasks import RunOutcome, Task, run_task

GRAPH_BAND = 0.02
"""The band the graph runner analyses its bags with."""


class GraphExecutor:
    """Runs every task's runs through the ROS graph, ``jobs`` graphs at a time.

    :param folder: where the runs' parameter files, bags and logs go.
    :param jobs: graphs in parallel, >= 1 (each is five processes).
    """

    kind = 'graph'
    store_name = 'graph-tasks'

    def __init__(self, folder: Path, jobs: int = 1) -> None:
        if jobs < 1:
            raise ValueError(f'jobs = {jobs!r} must be at least 1')
        self.folder = Path(folder)
        self.workers = jobs

    def run(self, tasks: Iterable[Task],
            function: Callable[[Task], Any] = run_task) -> Iterator[tuple[Task, list[RunOutcome]]]:
        from ..model.closed_loop import StepScenario as Scenario
        from ..study.doe_runner import run_trials
        from ..study.doe_trials import TrialPlan

        if function is not run_task:
            raise EngineError('the graph executor runs closed-loop runs only, not study jobs')

        self.folder.mkdir(parents=True, exist_ok=True)
        for task in tasks:
            if any(run.band != GRAPH_BAND for run in task.runs):
                raise EngineError(f'the graph runs are analysed with a {GRAPH_BAND} band; '
                                  f'this task asks for {task.runs[0].band}')
            first = task.runs[0]
            scenario = Scenario(first.setpoint_m, first.duration_s)
            plans = [TrialPlan(f'run-{task.digest[:16]}-{i}', (), dict(run.params))
                     for i, run in enumerate(task.runs)]
            results = run_trials(self.folder, plans, scenario, self.workers)
            failed = [r for r in results if not r.ok]
            if failed:
                raise EngineError(f'graph run {failed[0].key} failed: {failed[0].error}')
            yield task, [RunOutcome(
                settling_time_s=r.settling_time_s, settled=r.settled,
                response_s=r.response_s, final_x_m=r.final_a_m + r.final_b_m) for r in results]

    def close(self) -> None:
        pass

    def __enter__(self) -> 'GraphExecutor':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
