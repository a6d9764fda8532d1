"""Runs, tasks and the function a worker executes: a batch of runs -> settling times.

Everything a task carries is plain data (parameter dicts, floats, strings), so it
pickles small and means the same on any machine; the worker rebuilds the validated
:class:`~pneu_twin.model.params.PlantParams`, runs the compiled batch
:func:`~pneu_twin.model.closed_loop.simulate_batch` once, and analyses each run
with :func:`~pneu_twin.analysis.analyse_run`: the code path of ``pneu simulate``.
"""
from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

from pneu_control.contract import CONTROL_PERIOD_S

TASK_SCHEMA = 2
"""Version of the task hash and the stored result layout; bump when either changes."""

DEFAULT_BATCH_SIZE = 9
"""Runs per task.  With exact friction a 5 s run costs ~40 ms of CPU, so a task of 9
runs is ~0.4 s: long enough that a task's cost on a cluster (scheduling, a 6.5 kB
task and a 0.5 kB result pickled, ~11-15 ms measured) stays a few per cent, short
enough that a lost worker costs little and an L9 x L9 sweep (9 tasks) still spreads
over several workers (``benchmarks/bench_robust.py``)."""


@dataclass(frozen=True)
class RunSpec:
    """One closed-loop run: the 0 -> ``setpoint_m`` step at t = 0 on one parameter set.

    :param params: plain parameter dict (``PlantParams.to_dict()`` layout).
    :param setpoint_m: total setpoint X after the step [m].
    :param duration_s: simulated time [s]; a run that does not settle is censored here.
    :param band: settling band, fraction of the step, in (0, 1).
    :param period_s: control period [s] (the plant node's default, 1 ms).
    """

    params: Mapping[str, Any] = field(repr=False)
    setpoint_m: float = 0.1
    duration_s: float = 5.0
    band: float = 0.02
    period_s: float = CONTROL_PERIOD_S

    def key(self) -> list[Any]:
        """The run's inputs as plain data, for the task hash."""
        return [self.params, self.setpoint_m, self.duration_s, self.band, self.period_s]


@dataclass(frozen=True)
class RunOutcome:
    """What a run gave.

    :param settling_time_s: settling time of X [s], None when X did not settle.
    :param settled: whether X settled within the run.
    :param response_s: the study response [s]: the settling time, or the run
        duration when not settled (censored, a lower bound).
    :param final_x_m: X at the end of the run [m].
    """

    settling_time_s: float | None
    settled: bool
    response_s: float
    final_x_m: float

    def to_dict(self) -> dict[str, Any]:
        return dict(settling_time_s=self.settling_time_s, settled=self.settled,
                    response_s=self.response_s, final_x_m=self.final_x_m)


@dataclass(frozen=True)
class Task:
    """A batch of runs sharing one scenario: one call of the compiled batch function.

    :param index: position of the task in the plan.
    :param run_indices: indices of its runs in the sweep's run list.
    :param runs: the runs, in that order.
    :param fingerprint: :func:`code_fingerprint` of the client; a worker with other
        model code refuses the task rather than return other numbers.
    """

    index: int
    run_indices: tuple[int, ...]
    runs: tuple[RunSpec, ...] = field(repr=False)
    fingerprint: str = field(repr=False)

    def describe(self) -> str:
        return f'task {self.index} (runs {self.run_indices[0]}-{self.run_indices[-1]})'

    @property
    def digest(self) -> str:
        """sha-256 of the task's inputs and the model code: the resume key."""
        text = json.dumps({'schema': TASK_SCHEMA, 'code': self.fingerprint,
                           'runs': [run.key() for run in self.runs]},
                          sort_keys=True, allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()


_FINGERPRINTED = ('pneu_twin/model', 'pneu_twin/analysis', 'pneu_twin/run.py',
                  'pneu_twin/engine/tasks.py')
_FINGERPRINTED_DISTRIBUTIONS = ('numpy', 'numba', 'llvmlite')


@lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """sha-256 of the code that turns a run into numbers: model, loop law, analysis.

    Covers the sources of ``pneu_twin.model``, ``pneu_twin.analysis``, ``run.py``,
    this file and ``pneu_control.logic`` (the P law compiled into the loop), and the
    versions of numpy, numba and llvmlite.  A kernel change (e.g. the exact friction)
    gives another fingerprint, so stored results of the old kernel are not resumed.
    """
    import pneu_control.logic
    import pneu_twin

    root = Path(pneu_twin.__file__).resolve().parent.parent
    files: list[Path] = []
    for item in _FINGERPRINTED:
        path = root / item
        files.extend(sorted(path.rglob('*.py')) if path.is_dir() else [path])
    files.append(Path(pneu_control.logic.__file__).resolve())
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.name.encode() + b'\0' + path.read_bytes() + b'\0')
    for name in _FINGERPRINTED_DISTRIBUTIONS:
        digest.update(f'{name}=={metadata.version(name)}\0'.encode())
    return digest.hexdigest()


def plan_tasks(runs: Sequence[RunSpec], batch_size: int = DEFAULT_BATCH_SIZE) -> list[Task]:
    """Group runs into tasks: same scenario (setpoint, duration, period), run order, <= batch_size.

    The plan depends only on the runs and ``batch_size``, never on the executor, so
    every engine computes the same batches.

    :param runs: the sweep's runs.
    :param batch_size: most runs per task, >= 1.
    :raises ValueError: batch_size < 1.
    """
    if batch_size < 1:
        raise ValueError(f'batch_size = {batch_size!r} must be at least 1')
    groups: dict[tuple[float, float, float], list[int]] = {}
    for index, run in enumerate(runs):
        groups.setdefault((run.setpoint_m, run.duration_s, run.period_s), []).append(index)
    fingerprint = code_fingerprint()
    tasks: list[Task] = []
    for indices in groups.values():
        for start in range(0, len(indices), batch_size):
            chunk = tuple(indices[start:start + batch_size])
            tasks.append(Task(len(tasks), chunk, tuple(runs[i] for i in chunk), fingerprint))
    return tasks


def run_task(task: Task) -> list[RunOutcome]:
    """Simulate and analyse a task's runs (what a worker executes).

    :returns: one outcome per run, in the task's run order.
    :raises RuntimeError: this process runs other model code than the client.
    """
    if task.fingerprint != code_fingerprint():
        raise RuntimeError('this worker runs other model code than the client (code '
                           f'fingerprint {code_fingerprint()[:12]}, task {task.fingerprint[:12]}):'
                           ' install the same pneu-twin checkout on every worker')
    from ..model.closed_loop import StepScenario, settling_time_s, simulate_batch
    from ..model.params import params_from_dict

    first = task.runs[0]
    scenario = StepScenario(setpoint_m=first.setpoint_m, duration_s=first.duration_s)
    results = simulate_batch([params_from_dict(json.loads(json.dumps(run.params)))
                              for run in task.runs], scenario, period_s=first.period_s)
    outcomes = []
    for run, result in zip(task.runs, results):
        settling = settling_time_s(result, run.band)
        outcomes.append(RunOutcome(
            settling_time_s=settling, settled=settling is not None,
            response_s=settling if settling is not None else run.duration_s,
            final_x_m=float(result.total_m[-1])))
    return outcomes
