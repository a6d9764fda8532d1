"""The records of the graph study's trials: plans, results, their files and their bags.

ROS-free.  A trial's files in the study folder (``KEY`` = ``trial-N`` or
``confirmation``; :func:`trial_paths`): ``KEY.yaml`` (the plant parameters the graph
loads), ``KEY.mcap`` (the recording), ``KEY.log`` (the nodes' log lines) and
``KEY.result.json``, written last with the sha-256 of the trial's parameter dict and
scenario (:func:`params_hash`), so :func:`load_finished` can resume a study.
:func:`analyse_bag` turns a recording into a :class:`TrialResult`.
"""
from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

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


def trial_paths(folder: Path, key: str) -> dict[str, Path]:
    """The trial's files in the study folder, by extension (see :mod:`.doe_runner`)."""
    return {ext: folder / f'{key}.{ext}' for ext in ('yaml', 'mcap', 'log', 'result.json')}


def unfinished(folder: Path, keys: list[str]) -> int:
    """How many of the trials ``keys`` have no result file in ``folder`` yet: the most
    that can need a graph run (before planning; :func:`load_finished` checks hashes)."""
    return sum(not trial_paths(folder, key)['result.json'].is_file() for key in keys)


def load_finished(folder: Path, plan: TrialPlan, scenario: StepScenario) -> TrialResult | None:
    """The stored result of ``plan`` if its bag exists and its hash matches, else None."""
    paths = trial_paths(folder, plan.key)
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


def step_at_zero(run, scenario: StepScenario):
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


def analyse_bag(plan: TrialPlan, bag: Path, scenario: StepScenario, wall_s: float,
                 digest: str, attempts: int) -> TrialResult:
    from ..bag import read_run
    from ..model.closed_loop import settling_time_s

    run = read_run(bag)
    samples = len(run.a.t_s)
    if samples != scenario.samples or len(run.b.t_s) != scenario.samples:
        raise IncompleteBag(f'the bag holds {samples} states of A and {len(run.b.t_s)} of B; '
                            f'a complete run has {scenario.samples}')
    settling = settling_time_s(step_at_zero(run, scenario))
    return TrialResult(
        plan.key, plan.levels, True, settling_time_s=settling,
        response_s=settling if settling is not None else scenario.duration_s,
        settled=settling is not None, final_a_m=float(run.a.position_m[-1]),
        final_b_m=float(run.b.position_m[-1]), samples=samples, wall_s=wall_s,
        params_sha256=digest, number=plan.number, attempts=attempts)
