"""The whole fidelity study: readings and regime maps, as jobs of the sweep engine.

Every reading (its fit inside the reading's bounds, then its nine L9 trials) and
every regime map (one per area unit) is one :class:`~pneu_twin.engine.jobs.Job`,
run by any executor of :mod:`pneu_twin.engine.executors`: in this process (no
Dask), a local Dask cluster or an existing scheduler.  Each job computes exactly
what :func:`.fidelity_runner.run_reading` or :func:`.fidelity_regime.regime_map`
computes in this process, and its answer travels as JSON data (floats by
``repr``), so the study is identical to the bit on every engine; wall times alone
differ.  Jobs are submitted longest first so the workers drain evenly; with a
``store`` finished jobs are kept and a rerun resumes.
"""
from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..engine.jobs import Job, JobProgress, JobStore, make_jobs, run_jobs
from ..model.params import params_from_dict
from .fidelity_readings import Reading
from .fidelity_regime import AREA_SCALES, RegimeMap, regime_map
from .fidelity_runner import FitBudget, ReadingResult, run_reading

StudyProgress = Callable[[JobProgress, 'ReadingResult | RegimeMap | None'], None]
"""Called before any job and after each with the finished reading or map."""


@dataclass(frozen=True)
class FidelityStudy:
    """What the study found.

    :param readings: one result per reading, in the readings' order.
    :param maps: the regime maps (one per area unit), or None when not run.
    :param wall_s: wall time [s].
    :param engine: ``{'kind', 'workers'}`` of the executor that ran it.
    :param resumed: jobs loaded from the store rather than run.
    """

    readings: tuple[ReadingResult, ...]
    maps: tuple[RegimeMap, ...] | None
    wall_s: float
    engine: dict[str, Any]
    resumed: int = 0


def reading_answer(reading: Reading, budget: FitBudget) -> dict[str, Any]:
    """A reading's result as JSON data (what a reading job returns)."""
    result = run_reading(reading, budget)
    fitted = result.fitted_params
    return {'result': result.to_dict(),
            'fitted_params': None if fitted is None else fitted.to_dict()}


def reading_from_answer(answer: dict[str, Any]) -> ReadingResult:
    """The :class:`ReadingResult` back from :func:`reading_answer`'s data."""
    data = dict(answer['result'])
    fields = {f.name for f in dataclasses.fields(ReadingResult)} - {'extra', 'fitted_params'}
    kwargs = {name: data.pop(name) for name in fields if name in data}
    fitted = answer['fitted_params']
    return ReadingResult(**kwargs, extra=data,
                         fitted_params=None if fitted is None else params_from_dict(fitted))


def map_answer(area_scale: float) -> dict[str, Any]:
    """A regime map as JSON data (what a map job returns)."""
    return dataclasses.asdict(regime_map(area_scale))


def map_from_answer(answer: dict[str, Any]) -> RegimeMap:
    """The :class:`RegimeMap` back from :func:`map_answer`'s data."""
    return RegimeMap(
        **{k: tuple(v) if isinstance(v, list) else v for k, v in answer.items()
           if k not in ('p1_effect_s', 'unsettled')},
        p1_effect_s=tuple(tuple(row) for row in answer['p1_effect_s']),
        unsettled=tuple(tuple(row) for row in answer['unsettled']))


def _cost(reading: Reading) -> int:
    """A rough order of the work: fits with more free values first."""
    if reading.not_evaluated:
        return 0
    return 1 + reading.fit + reading.fit_dead_zone


def study_jobs(readings: Sequence[Reading], budget: FitBudget,
               with_maps: bool) -> list[Job]:
    """The study's jobs: readings first (index = reading order), then the maps.

    :returns: the jobs in submission order (maps and the costliest fits first).
    """
    options = dataclasses.asdict(budget)
    specs = [(reading.name, reading_answer, (reading, budget),
              {'reading': dataclasses.asdict(reading), 'budget': options})
             for reading in readings]
    if with_maps:
        specs += [(f'regime map at {1e-4 * scale:g} m^2', map_answer, (scale,),
                   {'regime_map_area_scale': scale}) for scale in AREA_SCALES]
    jobs = make_jobs(specs)
    maps, reading_jobs = jobs[len(readings):], jobs[:len(readings)]
    return maps + sorted(reading_jobs, key=lambda job: -_cost(readings[job.index]))


def run_study(readings: Sequence[Reading], budget: FitBudget = FitBudget(), *,
              with_maps: bool = True, executor: Any = None, store: Path | None = None,
              on_progress: StudyProgress | None = None) -> FidelityStudy:
    """Run the readings and (optionally) the regime maps.

    :param readings: the readings, in report order.
    :param budget: each fit's search budget.
    :param with_maps: also compute the regime map at each area unit.
    :param executor: where the jobs run (default: in this process, no Dask).
    :param store: folder of finished jobs to resume from and save to, or None.
    :param on_progress: see :data:`StudyProgress`.
    """
    from ..engine.executors import InProcessExecutor

    executor = executor if executor is not None else InProcessExecutor()
    began = time.perf_counter()
    jobs = study_jobs(readings, budget, with_maps)
    n = len(readings)

    resumed = [0]

    def progress(p: JobProgress) -> None:
        resumed[0] = p.resumed
        if on_progress is None:
            return
        item = None
        if p.last is not None:
            item = reading_from_answer(p.answer) if p.last.index < n \
                else map_from_answer(p.answer)
        on_progress(p, item)

    answers = run_jobs(jobs, executor, JobStore(store) if store is not None else None,
                       progress)
    return FidelityStudy(tuple(reading_from_answer(a) for a in answers[:n]),
                         tuple(map_from_answer(a) for a in answers[n:]) if with_maps else None,
                         time.perf_counter() - began,
                         {'kind': executor.kind, 'workers': executor.workers}, resumed[0])
