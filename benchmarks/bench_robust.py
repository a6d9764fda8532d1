"""`pneu robust` engine benchmark: runs per second in-process, with 1 and 2 local Dask
workers, and the cost of a task on the cluster (serialisation, scheduling).

The sweep is the default study's main sweep: the L9 of the sizes under the L9 of the
default noise (81 runs of 5 s, 9 runs per task), without the analysis.  Each engine
is warmed first (numba loads its cache in every worker process), so the figures are
the steady state; cluster start-up and warm-up are printed apart.  The results of
every engine are checked equal to the bit.  On 2 shared cores with other work on the
machine, 2 workers cannot reach 2x: the load average is printed beside the figures.
"""
from __future__ import annotations

import os
import pickle
import time

DURATION_S = 5.0


def _runs(duration_s: float):
    from pneu_twin.study.robust_study import RobustConfig, plan_study

    config = RobustConfig(duration_s=duration_s)
    plan = plan_study(config)
    return [run for number, levels in enumerate(plan.design, start=1)
            for run in plan.runs_at([int(v) for v in levels], f'trial-{number}', config)]


def _timed(runs, executor, batch_size: int = 9):
    from pneu_twin.engine.sweep import run_sweep

    start = time.perf_counter()
    outcomes = run_sweep(runs, executor, None, batch_size)
    return time.perf_counter() - start, outcomes


def _task_overhead(executor, n_tasks: int = 40) -> float:
    """Wall time per task of tasks that do almost nothing (1 run of 1 ms) [s]."""
    runs = _runs(0.001)[:n_tasks]
    wall, _ = _timed(runs, executor, batch_size=1)
    return wall / n_tasks


def main() -> None:
    from pneu_twin.engine.executors import InProcessExecutor, dask_executor
    from pneu_twin.engine.tasks import plan_tasks

    runs = _runs(DURATION_S)
    tasks = plan_tasks(runs)
    local = InProcessExecutor()
    _timed(_runs(0.01)[:2], local)   # compile / load the numba cache
    in_wall, reference = _timed(runs, local)
    task_bytes = sum(len(pickle.dumps(t)) for t in tasks) / len(tasks)
    result_bytes = len(pickle.dumps(reference[:len(tasks[0].runs)]))
    print(f'sweep: {len(runs)} runs of {DURATION_S:g} s in {len(tasks)} tasks; a task pickles to '
          f'{task_bytes / 1e3:.1f} kB, its result to {result_bytes / 1e3:.2f} kB')
    in_overhead = _task_overhead(local)
    print(f'in-process: {in_wall:.2f} s, {len(runs) / in_wall:.2f} runs/s '
          f'({in_wall / len(tasks):.2f} s per task); per-task floor {in_overhead * 1e3:.1f} ms; '
          f'load average {os.getloadavg()[0]:.1f}')
    for workers in (1, 2):
        start = time.perf_counter()
        with dask_executor(workers=workers) as executor:
            started = time.perf_counter() - start
            warm_start = time.perf_counter()
            executor.client.run(lambda: _warm())
            warm = time.perf_counter() - warm_start
            wall, outcomes = _timed(runs, executor)
            overhead = _task_overhead(executor)
        same = outcomes == reference
        print(f'local cluster, {workers} worker(s): start {started:.1f} s, warm-up {warm:.1f} s; '
              f'sweep {wall:.2f} s, {len(runs) / wall:.2f} runs/s = {in_wall / wall:.2f}x '
              f'in-process; per-task floor {overhead * 1e3:.1f} ms; results identical: {same}; '
              f'load average {os.getloadavg()[0]:.1f}')
    # The machine's load drifts: the baseline again, after the clusters.
    again, _ = _timed(runs, local)
    print(f'in-process again: {again:.2f} s, {len(runs) / again:.2f} runs/s; load average (1 min) '
          f'{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores')


def _warm() -> None:
    from pneu_twin.engine.tasks import plan_tasks, run_task
    for task in plan_tasks(_runs(0.01)[:1]):
        run_task(task)


if __name__ == '__main__':
    main()
