"""Run trials of the L9 study through the ROS graph, in parallel, resumable. No argparse.

Each trial is one ``pneu launch --sim-time`` in a child process (plant, controllers,
splitter, recorder: lock-step sim time, so the run is deterministic), with its own
``ROS_DOMAIN_ID`` claimed by :func:`pneu_twin.domain.claim_domain`.  By default the
graph is composed (``--composed``: every node in that one child process, one executor;
the same bag to the bit, several times faster); ``composed=False`` runs one process
per node.  A child process rather than a graph in this one: the rclpy context takes
its domain from the environment of the process, so two trials in parallel need two
processes anyway; and a trial that hangs or crashes cannot take the study with it.

Files per trial, in the study folder (``KEY`` = ``trial-N`` or ``confirmation``):

- ``KEY.yaml``: the plant parameters the graph loads (``--params``).
- ``KEY.mcap``: the recording; ``KEY.log``: the nodes' log lines.
- ``KEY.result.json``: written last (atomically), with the sha-256 of the trial's
  parameter dict and scenario.  A trial whose bag and result exist and whose hash
  matches is not run again (resume); anything else is run afresh.

The step is analysed at t = 0, where the lock-step graph applies it (the bag's
setpoint time is its late receipt by the recorder; see :func:`_step_at_zero`).  A bag
with samples lost by DDS (a loaded machine) is recorded again, once.

Not settled within the run: the settling time is *censored*: the response used is
the run duration (a lower bound of the true settling time), flagged ``settled:
false`` in the result, so the Taguchi analysis still gets nine responses and the
report says which ones are bounds.

Nothing here imports ROS; the analysis of each bag is the ROS-free reader's.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:   # annotations only: the model's import costs numba's start-up
    from ..model.closed_loop import StepScenario

RESULT_SCHEMA = 2
"""Version of ``KEY.result.json``; a result of another version is rerun."""


@dataclass(frozen=True)
class TrialPlan:
    """One run to do.

    :param key: file stem, ``trial-N`` or ``confirmation``.
    :param levels: levels of P1..P4 (1-3).
    :param params: the plant parameter dict written to ``KEY.yaml`` (and hashed).
    :param number: the trial's number in the L9 (1-9), None for the confirmation.
    """

    key: str
    levels: tuple[int, ...]
    params: Mapping[str, Any] = field(repr=False)
    number: int | None = None


@dataclass(frozen=True)
class TrialResult:
    """A finished (or failed) trial.

    :param key: file stem of the trial.
    :param levels: levels of P1..P4.
    :param ok: the graph ran and the bag was analysed.
    :param error: why not, one line ('' when ok).
    :param settling_time_s: total (X) settling time [s] from the bag; None if not
        settled within the run or failed.
    :param response_s: the Taguchi response [s]: the settling time, or the run
        duration when not settled (censored); None if failed.
    :param settled: whether X settled within the run.
    :param final_a_m: A's position at the end of the run [m] (None if failed).
    :param final_b_m: B's position at the end of the run [m].
    :param samples: states of A in the bag.
    :param wall_s: wall time of the graph run [s] (of the run that produced it).
    :param resumed: taken from an earlier run's files, not run now.
    :param params_sha256: hash of the parameter dict and scenario.
    :param number: L9 trial number, None for the confirmation.
    :param attempts: graph runs it took (a bag with lost samples is run again).
    """

    key: str
    levels: tuple[int, ...]
    ok: bool
    error: str = ''
    settling_time_s: float | None = None
    response_s: float | None = None
    settled: bool = False
    final_a_m: float | None = None
    final_b_m: float | None = None
    samples: int = 0
    wall_s: float = 0.0
    resumed: bool = False
    params_sha256: str = ''
    number: int | None = None
    attempts: int = 1

    def to_dict(self) -> dict[str, Any]:
        return {name: (list(value) if isinstance(value, tuple) else value)
                for name, value in self.__dict__.items()}


@dataclass(frozen=True)
class Progress:
    """Where the batch is, for a progress display.

    :param done: trials finished (run, resumed or failed).
    :param total: trials in the batch.
    :param failed: trials that failed so far.
    :param elapsed_s: wall time since the batch started [s].
    :param left_s: estimated wall time left [s]; None before the first run finishes.
    :param last: the trial that just finished, None at the start.
    """

    done: int
    total: int
    failed: int
    elapsed_s: float
    left_s: float | None
    last: TrialResult | None


def params_hash(params: Mapping[str, Any], scenario: StepScenario) -> str:
    """sha-256 of the parameter dict and the scenario: equal hash, same recording.

    The scenario enters by the three figures a graph trial runs (a step at t = 0 from
    0), so results stored before the scenario class was shared still resume.
    """
    figures = {'setpoint_m': scenario.setpoint_m, 'duration_s': scenario.duration_s,
               'period_s': scenario.period_s}
    text = json.dumps({'params': params, 'scenario': figures, 'schema': RESULT_SCHEMA},
                      sort_keys=True, default=list)
    return hashlib.sha256(text.encode()).hexdigest()


def trial_timeout_s(scenario: StepScenario) -> float:
    """Wall-time limit of one graph run [s]: generous, the machine may be loaded.

    A lock-step run takes ~1.7 s of wall time per simulated second on an idle
    2-core machine, plus ~3 s to start the five node processes.
    """
    return 60.0 + 20.0 * scenario.duration_s


def _paths(folder: Path, key: str) -> dict[str, Path]:
    return {ext: folder / f'{key}.{ext}' for ext in ('yaml', 'mcap', 'log', 'result.json')}


def load_finished(folder: Path, plan: TrialPlan, scenario: StepScenario) -> TrialResult | None:
    """The stored result of ``plan`` if its bag exists and its hash matches, else None."""
    paths = _paths(folder, plan.key)
    if not (paths['mcap'].is_file() and paths['result.json'].is_file()):
        return None
    try:
        stored = json.loads(paths['result.json'].read_text())
    except (OSError, ValueError):
        return None
    if stored.get('params_sha256') != params_hash(plan.params, scenario) or not stored.get('ok'):
        return None
    stored['levels'] = tuple(stored['levels'])
    stored['resumed'] = True
    return TrialResult(**stored)


def _step_at_zero(run, scenario: StepScenario):
    """The run with its setpoints placed at t = 0, where the lock-step graph applied them.

    The bag times a setpoint by its receipt on the recorder's clock; the latched
    setpoint can reach a loaded recorder seconds of sim time late (seen: 3.257 s),
    which would move the analysed step.  In these runs the controllers answer no
    state before they have their setpoint (``wait_for_setpoint``), so the step is at
    t = 0 by construction, exactly as in the offline simulation.
    """
    import dataclasses

    import numpy as np

    from ..run import SetpointEvents

    values = np.unique(run.setpoint.position_m)
    if values.size != 1 or abs(values[0] - scenario.setpoint_m) > 1e-12:
        raise ValueError(f'the bag holds setpoints {values.tolist()} m, the scenario one step '
                         f'to {scenario.setpoint_m} m')
    at_zero = lambda events: (SetpointEvents(np.zeros(1), events.position_m[-1:])  # noqa: E731
                              if len(events.t_s) else events)
    return dataclasses.replace(run, setpoint=at_zero(run.setpoint),
                               setpoint_a=at_zero(run.setpoint_a),
                               setpoint_b=at_zero(run.setpoint_b))


class IncompleteBag(Exception):
    """The recorder missed samples (DDS loss under load); a rerun records them all."""


def _analyse_bag(plan: TrialPlan, bag: Path, scenario: StepScenario, wall_s: float,
                 digest: str, attempts: int) -> TrialResult:
    from ..analysis import analyse_run
    from ..bag import read_run

    run = read_run(bag)
    samples = len(run.a.t_s)
    if samples != scenario.samples or len(run.b.t_s) != scenario.samples:
        raise IncompleteBag(f'the bag holds {samples} states of A and {len(run.b.t_s)} of B; '
                            f'a complete run has {scenario.samples}')
    step = analyse_run(_step_at_zero(run, scenario)).steps[0]
    settling = step.total.settling_time_s
    return TrialResult(
        plan.key, plan.levels, True, settling_time_s=settling,
        response_s=settling if settling is not None else scenario.duration_s,
        settled=settling is not None, final_a_m=float(run.a.position_m[-1]),
        final_b_m=float(run.b.position_m[-1]), samples=samples, wall_s=wall_s,
        params_sha256=digest, number=plan.number, attempts=attempts)


def _launch_command(paths: Mapping[str, Path], scenario: StepScenario,
                    composed: bool = True) -> list[str]:
    return [sys.executable, '-u', '-m', 'pneu_twin.cli', 'launch', '--sim-time',
            '--params', str(paths['yaml']), '--setpoint', repr(scenario.setpoint_m),
            '--duration', repr(scenario.duration_s), '--period', repr(scenario.period_s),
            '--record', str(paths['mcap'])] + (['--composed'] if composed else [])


def _stop(proc: subprocess.Popen) -> None:
    # `pneu launch` turns SIGTERM into an orderly stop of its nodes (they run in
    # sessions of their own, so they must be stopped by it, not by us).
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(15.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


MAX_ATTEMPTS = 3
"""Graph runs per trial: a bag with samples lost by DDS is recorded once more (the
lock-step run is deterministic, so a rerun is the same run)."""


def run_trial(folder: Path, plan: TrialPlan, scenario: StepScenario,
              composed: bool = True) -> TrialResult:
    """Run one trial through the graph (unless finished before) and analyse its bag.

    Never raises for a trial's own failure: the result says what went wrong.

    :param composed: the graph's nodes in one process (else one process per node);
        the bag is the same either way, so a finished trial resumes in both.
    """
    finished = load_finished(folder, plan, scenario)
    if finished is not None:
        return finished
    paths = _paths(folder, plan.key)
    try:
        paths['yaml'].write_text(yaml.safe_dump(dict(plan.params), sort_keys=False))
    except OSError as error:
        return TrialResult(plan.key, plan.levels, False, number=plan.number,
                           error=f'cannot write {paths["yaml"]}: {error.strerror or error}')
    for attempt in range(1, MAX_ATTEMPTS + 1):
        result = _attempt(paths, plan, scenario, attempt, composed)
        if not isinstance(result, IncompleteBag):
            return result
    return TrialResult(plan.key, plan.levels, False, number=plan.number, attempts=MAX_ATTEMPTS,
                       error=f'{result} ({MAX_ATTEMPTS} attempts; log: {paths["log"]})')


def _attempt(paths: Mapping[str, Path], plan: TrialPlan, scenario: StepScenario,
             attempt: int, composed: bool = True) -> TrialResult | IncompleteBag:
    from ..domain import CLAIMED_DOMAIN_ENV, claim_domain

    digest = params_hash(plan.params, scenario)
    failed = lambda error, wall_s=0.0: TrialResult(  # noqa: E731
        plan.key, plan.levels, False, error=error, wall_s=wall_s, number=plan.number,
        attempts=attempt)
    for stale in (paths['result.json'], paths['mcap']):
        stale.unlink(missing_ok=True)   # the recorder refuses to overwrite a bag
    lease = claim_domain()
    start = time.monotonic()
    try:
        with open(paths['log'], 'a' if attempt > 1 else 'w') as log:
            proc = subprocess.Popen(_launch_command(paths, scenario, composed), stdout=log,
                                    stderr=subprocess.STDOUT, text=True,
                                    env={**os.environ, **lease.env(),
                                         CLAIMED_DOMAIN_ENV: str(lease.domain_id)})
            try:
                status = proc.wait(trial_timeout_s(scenario))
            except subprocess.TimeoutExpired:
                _stop(proc)
                return failed(f'no end after {trial_timeout_s(scenario):.0f} s of wall time '
                              f'(log: {paths["log"]})', time.monotonic() - start)
            except BaseException:
                _stop(proc)   # interrupted: leave no graph behind
                raise
    finally:
        lease.release()
    wall_s = time.monotonic() - start
    if status != 0:
        return failed(f'the graph exited with status {status}: {_last_error(paths["log"])} '
                      f'(log: {paths["log"]})', wall_s)
    try:
        result = _analyse_bag(plan, paths['mcap'], scenario, wall_s, digest, attempt)
    except IncompleteBag as incomplete:
        return incomplete
    except Exception as error:   # a truncated or unreadable bag is this trial's failure
        return failed(f'cannot analyse {paths["mcap"]}: {error}', wall_s)
    tmp = paths['result.json'].with_suffix('.tmp')
    tmp.write_text(json.dumps(result.to_dict(), indent=2) + '\n')
    tmp.replace(paths['result.json'])   # a result file on disk means a finished trial
    return result


def _last_error(log: Path) -> str:
    """The most telling line of a failed run's log, for a one-line report."""
    try:
        lines = [line.strip() for line in log.read_text().splitlines() if line.strip()]
    except OSError:
        return 'no log'
    for line in reversed(lines):
        if 'error' in line.lower() or 'died' in line:
            return line
    return lines[-1] if lines else 'empty log'


def run_trials(folder: Path, plans: Sequence[TrialPlan], scenario: StepScenario, jobs: int = 1,
               on_progress: Callable[[Progress], None] | None = None,
               composed: bool = True) -> list[TrialResult]:
    """Run ``plans`` with up to ``jobs`` graphs at once; results in plan order.

    :param folder: the study folder (must exist).
    :param jobs: graphs run in parallel, >= 1; each in its own ROS domain.
    :param on_progress: called (from worker threads, one at a time) at the start and
        after each trial.
    :param composed: each graph in one process (default), else one process per node.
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
            # Remaining trials run `jobs` at a time, each about as long as the mean so far.
            left = math.ceil((len(plans) - done) / jobs) * (sum(ran_wall) / len(ran_wall))
        elif last is not None and last.resumed:
            left = None   # nothing ran yet: no rate to extrapolate
        failed = sum(not result.ok for result in results.values())
        on_progress(Progress(done, len(plans), failed, elapsed, left, last))

    def work(index: int) -> None:
        result = run_trial(folder, plans[index], scenario, composed)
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
    with ThreadPoolExecutor(max_workers=jobs, thread_name_prefix='trial') as pool:
        for future in [pool.submit(work, index) for index in to_run]:
            future.result()
    return [results[index] for index in range(len(plans))]
