"""Offline checks of the graph study (ROS-free): graph vs offline simulation, the
full-factorial optimum against the L9 optimum, and the confirmation figures.

Responses follow the runner's censoring rule: a run that does not settle counts as
its duration (a lower bound), and among equal responses a settled run ranks ahead
of a censored one.
"""
from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .doe_trials import TrialResult

if TYPE_CHECKING:   # annotations only: importing the model costs numba's start-up
    from ..engine.executors import Executor
    from ..model.closed_loop import StepScenario
    from ..model.params import PlantParams


@dataclass(frozen=True)
class OfflineComparison:
    """One graph run against the offline closed loop of the same parameters.

    :param key: the trial's file stem.
    :param levels: levels of P1..P4.
    :param graph_settling_time_s: from the bag [s] (None: not settled).
    :param offline_settling_time_s: from ``simulate`` [s] (None: not settled).
    :param settling_gap_s: |graph - offline| [s]; 0 when neither settled, None when
        only one did.
    :param max_position_gap_m: largest |graph - offline| of A's and B's positions
        over every sample [m].
    :param final_gap_m: largest |graph - offline| of the final positions of A and B [m].
    :param equal: settling gap <= one control period and position gap <= 1e-9 m.
    """

    key: str
    levels: tuple[int, ...]
    graph_settling_time_s: float | None
    offline_settling_time_s: float | None
    settling_gap_s: float | None
    max_position_gap_m: float
    final_gap_m: float
    equal: bool


@dataclass(frozen=True)
class FactorialCheck:
    """The L9 optimum among all 3^4 = 81 size combinations (offline batch).

    :param combinations: 81.
    :param not_settled: combinations that did not settle within the run (censored).
    :param true_optimum_levels: the combination with the smallest response.
    :param true_optimum_settling_time_s: its settling time [s] (None: none settled).
    :param l9_optimum_levels: the Taguchi optimum of the L9 analysis.
    :param l9_optimum_settling_time_s: its offline settling time [s] (None: not settled).
    :param l9_optimum_rank: 1 = best of the 81; equal responses share the better rank.
    :param gap_s: L9 optimum's response minus the true optimum's [s] (censored
        responses count as the run duration, so this is then a lower bound).
    :param matches: the L9 optimum is (one of) the true optimum.
    :param top: the five best combinations as (levels, settling time [s] or None).
    :param wall_s: wall time of the 81-run batch and its analysis [s].
    """

    combinations: int
    not_settled: int
    true_optimum_levels: tuple[int, ...]
    true_optimum_settling_time_s: float | None
    l9_optimum_levels: tuple[int, ...]
    l9_optimum_settling_time_s: float | None
    l9_optimum_rank: int
    gap_s: float
    matches: bool
    top: tuple[tuple[tuple[int, ...], float | None], ...]
    wall_s: float


@dataclass(frozen=True)
class Confirmation:
    """The run at the predicted optimum against the Taguchi prediction.

    :param levels: the optimal levels.
    :param predicted_s: the additive prediction of the mean settling time [s].
    :param predicted_from_sn_s: the RMS settling time the predicted S/N implies [s].
    :param measured_s: the graph run's response [s] (None: the run failed).
    :param settled: whether it settled within the run (else measured is censored).
    :param error_s: measured - predicted [s].
    :param source: 'graph run' or 'trial N of the design' (levels already ran).
    :param failure: why the run failed ('' when it did not).
    """

    levels: tuple[int, ...]
    predicted_s: float
    predicted_from_sn_s: float
    measured_s: float | None
    settled: bool
    error_s: float | None
    source: str
    failure: str = ''


def to_plain(value: Any) -> Any:
    """A result dataclass (or nest of them) as JSON-ready dicts and lists."""
    if dataclasses.is_dataclass(value):
        return {f.name: to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        return [to_plain(item) for item in value]
    if isinstance(value, Mapping):
        return {key: to_plain(item) for key, item in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    return value


def _response_key(settling_s: float | None, duration_s: float) -> tuple[float, int]:
    return (settling_s, 0) if settling_s is not None else (duration_s, 1)


def compare_with_offline(folder: Path, trials: Sequence[TrialResult],
                         params: Mapping[str, Mapping[str, Any]],
                         scenario: StepScenario) -> list[OfflineComparison]:
    """Each successful trial's bag against ``simulate_batch`` of the same parameters.

    :param folder: the study folder holding ``KEY.mcap``.
    :param params: parameter dict per trial key (as written to ``KEY.yaml``).
    """
    from ..bag import read_run
    from ..model.closed_loop import position_gap, settling_time_s, simulate_batch
    from ..model.params import params_from_dict

    done = [trial for trial in trials if trial.ok]
    if not done:
        return []
    offline = simulate_batch([params_from_dict(dict(params[trial.key])) for trial in done],
                             scenario)
    out = []
    for trial, sim in zip(done, offline):
        positions = position_gap(read_run(folder / f'{trial.key}.mcap'), sim)
        settling = settling_time_s(sim)
        graph = trial.settling_time_s
        gap = (abs(graph - settling) if graph is not None and settling is not None
               else 0.0 if graph is None and settling is None else None)
        out.append(OfflineComparison(
            trial.key, trial.levels, graph, settling, gap, positions.max_m, positions.final_m,
            equal=gap is not None and gap <= scenario.period_s and positions.max_m <= 1e-9))
    return out


def factorial_check(base: PlantParams, l9_optimum: Sequence[int], scenario: StepScenario,
                    executor: Executor | None = None) -> FactorialCheck:
    """Simulate all 81 size combinations offline and rank the L9 optimum among them.

    :param base: the base ``PlantParams`` the sizes are applied to.
    :param l9_optimum: the levels the Taguchi analysis chose.
    :param executor: where the 81 runs go (:mod:`pneu_twin.engine.executors`; a Dask
        executor spreads them over a cluster); None: in this process.
    """
    import time

    from ..engine.executors import InProcessExecutor
    from ..engine.sweep import run_sweep
    from ..engine.tasks import RunSpec
    from .sizes import sized_params

    start = time.monotonic()
    levels = list(itertools.product((1, 2, 3), repeat=4))
    runs = [RunSpec(sized_params(base, combo).to_dict(), scenario.setpoint_m, scenario.duration_s,
                    period_s=scenario.period_s) for combo in levels]
    outcomes = run_sweep(runs, executor if executor is not None else InProcessExecutor())
    settling = {combo: outcome.settling_time_s for combo, outcome in zip(levels, outcomes)}
    keys = {combo: _response_key(value, scenario.duration_s) for combo, value in settling.items()}
    ranked = sorted(levels, key=keys.__getitem__)
    best = ranked[0]
    chosen = tuple(int(level) for level in l9_optimum)
    rank = 1 + sum(keys[combo] < keys[chosen] for combo in levels)
    return FactorialCheck(
        combinations=len(levels), not_settled=sum(value is None for value in settling.values()),
        true_optimum_levels=best, true_optimum_settling_time_s=settling[best],
        l9_optimum_levels=chosen, l9_optimum_settling_time_s=settling[chosen],
        l9_optimum_rank=rank, gap_s=keys[chosen][0] - keys[best][0],
        matches=keys[chosen] == keys[best],
        top=tuple((combo, settling[combo]) for combo in ranked[:5]),
        wall_s=time.monotonic() - start)
