"""Run trials of the L9 study through the ROS graph, in parallel, resumable. No argparse.

Each trial is the twin's graph (:func:`pneu_twin.graph_wiring.graph_for_params`:
plant, controllers, splitter, recorder, lock-step sim time, so the run is
deterministic) run by :func:`pneu_twin.graph_run.run_graph` on its own
``ROS_DOMAIN_ID``, claimed by :func:`pneu_twin.domain.claim_domain` for the trial.
Where it runs:

- composed (default), by one long-lived worker process with a lane per job
  (:mod:`.doe_workers`, :mod:`pneu_twin.graph_worker`) in a child it forks per trial:
  every node in that child, one executor, its own rclpy context on the trial's
  domain; the worker's start-up (Python, rclpy, numba) is paid once per study, not
  per trial;
- ``per_trial_process=True``: composed in a child process of its own per trial
  (the path before issue 12, kept as the benchmark's baseline);
- ``composed=False``: one process per node, under a child process per trial.

Not in this process: a trial that hangs or crashes cannot take the study with it.

Files per trial, in the study folder (``KEY`` = ``trial-N`` or ``confirmation``;
their records are :mod:`.doe_trials`):

- ``KEY.yaml``: the plant parameters the graph loads (its ``preset``).
- ``KEY.mcap``: the recording; ``KEY.log``: the nodes' log lines.
- ``KEY.result.json``: written last (atomically), with the sha-256 of the trial's
  parameter dict and scenario.  A trial whose bag and result exist and whose hash
  matches is not run again (resume); anything else is run afresh.

The step is analysed at t = 0, where the lock-step graph applies it (the bag's
setpoint time is its late receipt by the recorder; see
:func:`~.doe_trials.step_at_zero`).  A bag
with samples lost by DDS (a loaded machine) is recorded again: up to
:data:`MAX_ATTEMPTS` graph runs in all.

Not settled within the run: the settling time is *censored*: the response used is
the run duration (a lower bound of the true settling time), flagged ``settled:
false`` in the result, so the Taguchi analysis still gets nine responses and the
report says which ones are bounds.

Nothing here imports ROS (the graphs run in the child processes); the analysis of
each bag is the ROS-free reader's.
"""
from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import wait as futures_wait
from pathlib import Path
from typing import TYPE_CHECKING

import yaml

from .doe_graphs import in_child, in_worker, last_error, trial_graph, trial_timeout_s
from .doe_trials import (IncompleteBag, Progress, TrialPlan, TrialResult, analyse_bag,
                         load_finished, params_hash, trial_paths)

if TYPE_CHECKING:   # annotations only: the model's import costs numba's start-up
    from ..model.closed_loop import StepScenario
    from .doe_worker_pool import WorkerPool

WAIT_S = 0.1   # the longest the study's thread waits before it looks at signals again [s]
MAX_ATTEMPTS = 3
"""Graph runs per trial: a bag with samples lost by DDS is recorded again, up to this
many runs in all (the lock-step run is deterministic, so a rerun is the same run)."""


def run_trial(folder: Path, plan: TrialPlan, scenario: StepScenario,
              composed: bool = True, cancel: threading.Event | None = None,
              pool: WorkerPool | None = None) -> TrialResult:
    """Run one trial through the graph (unless finished before) and analyse its bag.

    Never raises for a trial's own failure: the result says what went wrong.

    :param composed: the graph's nodes in one process (else one process per node);
        the bag is the same either way, so a finished trial resumes in both.
    :param cancel: once set, a running graph is stopped and the trial fails.
    :param pool: the worker a composed graph runs in; None: a child process for the
        trial (the graph composed in it, or a process per node under it).
    """
    finished = load_finished(folder, plan, scenario)
    if finished is not None:
        return finished
    paths = trial_paths(folder, plan.key)
    try:
        paths['yaml'].write_text(yaml.safe_dump(dict(plan.params), sort_keys=False))
    except OSError as error:
        return TrialResult(plan.key, plan.levels, False, number=plan.number,
                           error=f'cannot write {paths["yaml"]}: {error.strerror or error}')
    for attempt in range(1, MAX_ATTEMPTS + 1):
        result = _attempt(paths, plan, scenario, attempt, composed, cancel,
                          pool if composed else None)
        if not isinstance(result, IncompleteBag):
            return result
    return TrialResult(plan.key, plan.levels, False, number=plan.number, attempts=MAX_ATTEMPTS,
                       error=f'{result} ({MAX_ATTEMPTS} attempts; log: {paths["log"]})')


def _attempt(paths: Mapping[str, Path], plan: TrialPlan, scenario: StepScenario,
             attempt: int, composed: bool = True, cancel: threading.Event | None = None,
             pool: WorkerPool | None = None) -> TrialResult | IncompleteBag:
    from ..domain import claim_domain

    digest = params_hash(plan.params, scenario)
    failed = lambda error, wall_s=0.0: TrialResult(  # noqa: E731
        plan.key, plan.levels, False, error=error, wall_s=wall_s, number=plan.number,
        attempts=attempt)
    for stale in (paths['result.json'], paths['mcap']):
        stale.unlink(missing_ok=True)   # the recorder refuses to overwrite a bag
    try:
        graph = trial_graph(paths, plan, scenario, composed)
    except ValueError as error:      # ParameterError included
        return failed(f'{error} (parameters: {paths["yaml"]})')
    timeout_s = trial_timeout_s(scenario)
    lease = claim_domain()
    start = time.monotonic()
    try:
        run = in_worker if pool is not None else in_child
        status = run(graph, paths['log'], attempt > 1, lease, timeout_s, cancel, pool)
    finally:
        lease.release()
    wall_s = time.monotonic() - start
    if status in ('interrupted', 'timeout'):
        return failed('interrupted' if status == 'interrupted' else
                      f'no end after {timeout_s:.0f} s of wall time (log: {paths["log"]})',
                      wall_s)
    if isinstance(status, str):     # the worker died: what it said
        return failed(f'the graph worker died: {status} (log: {paths["log"]})', wall_s)
    if status != 0:
        return failed(f'the graph exited with status {status}: {last_error(paths["log"])} '
                      f'(log: {paths["log"]})', wall_s)
    try:
        result = analyse_bag(plan, paths['mcap'], scenario, wall_s, digest, attempt)
    except IncompleteBag as incomplete:
        return incomplete
    except Exception as error:   # a truncated or unreadable bag is this trial's failure
        return failed(f'cannot analyse {paths["mcap"]}: {error}', wall_s)
    tmp = paths['result.json'].with_suffix('.tmp')
    tmp.write_text(json.dumps(result.to_dict(), indent=2) + '\n')
    tmp.replace(paths['result.json'])   # a result file on disk means a finished trial
    return result


def run_trials(folder: Path, plans: Sequence[TrialPlan], scenario: StepScenario, jobs: int = 1,
               on_progress: Callable[[Progress], None] | None = None,
               composed: bool = True, pool: WorkerPool | None = None,
               per_trial_process: bool = False,
               after_trial: Callable[[TrialResult], None] | None = None) -> list[TrialResult]:
    """Run ``plans`` with up to ``jobs`` graphs at once; results in plan order.

    :param folder: the study folder (must exist).
    :param jobs: graphs run in parallel, >= 1; each in its own ROS domain.
    :param on_progress: called (from worker threads, one at a time) at the start and
        after each trial.
    :param composed: each graph in one process (default), else one process per node.
    :param pool: the worker composed graphs run in (kept open for the caller's next
        runs); None: a pool of ``jobs`` lanes for these trials, closed at the end.
    :param per_trial_process: a composed graph in a child process of its own per
        trial instead of a worker (the path before issue 12; the benchmark's baseline).
    :param after_trial: called in the job's thread with each trial that ran and
        succeeded, before the job takes its next trial (so it should be quick: hand
        the work to a thread of its own); what it raises is ignored.
    """
    if jobs < 1:
        raise ValueError(f'jobs = {jobs!r} must be >= 1')
    start = time.monotonic()
    lock = threading.Lock()
    results: dict[int, TrialResult] = {}
    ran_wall: list[float] = []

    def report(last: TrialResult | None) -> None:
        if on_progress is None:
            return
        done = len(results)
        elapsed = time.monotonic() - start
        left = None
        if done == len(plans):
            left = 0.0
        elif ran_wall:
            # Remaining trials at the rate so far (a trial's own wall time includes the
            # wait behind its lane's previous one: doe_workers.PIPELINE_DEPTH).
            left = (len(plans) - done) * (time.monotonic() - start) / len(ran_wall)
        elif last is not None and last.resumed:
            left = None   # nothing ran yet: no rate to extrapolate
        failed = sum(not result.ok for result in results.values())
        on_progress(Progress(done, len(plans), failed, elapsed, left, last))

    cancel = threading.Event()   # the graphs run in sessions of their own: no Ctrl-C

    own_pool = None
    if composed and not per_trial_process and pool is None:
        from .doe_worker_pool import WorkerPool
        pool = own_pool = WorkerPool(jobs)
    if per_trial_process or not composed:
        pool = None

    def work(index: int) -> None:
        result = run_trial(folder, plans[index], scenario, composed, cancel, pool)
        if after_trial is not None and result.ok and not result.resumed:
            try:
                after_trial(result)
            except Exception:   # noqa: BLE001  the caller does that work again later
                pass
        with lock:
            results[index] = result
            if result.wall_s > 0:
                ran_wall.append(result.wall_s)
            report(result)

    with lock:
        report(None)
        # Finished trials first, so the time left counts only the trials to run.
        to_run = []
        for index, plan in enumerate(plans):
            finished = load_finished(folder, plan, scenario)
            if finished is None:
                to_run.append(index)
            else:
                results[index] = finished
                report(finished)
    try:
        if pool is not None and to_run:
            pool.prestart(len(to_run))   # its start-up overlaps what follows
        # each lane takes its next trial while one runs (doe_workers.PIPELINE_DEPTH)
        threads_n = pool.slots if pool is not None else jobs
        with ThreadPoolExecutor(max_workers=threads_n, thread_name_prefix='trial') as threads:
            futures = []
            try:
                futures.extend(threads.submit(work, index) for index in to_run)
                # Timed waits: a signal that the kernel gives another thread (this one
                # had it blocked, e.g. in a fork) is handled within WAIT_S, not only
                # when a trial ends.
                while futures_wait(futures, timeout=WAIT_S).not_done:
                    pass
                for future in futures:
                    future.result()
            except BaseException:    # interrupted: stop the running graphs, start no more
                cancel.set()
                if pool is not None:
                    pool.interrupt()      # at once, not at each trial's next look
                for future in futures:
                    future.cancel()
                raise
    finally:
        if own_pool is not None:
            own_pool.close()
    return [results[index] for index in range(len(plans))]
