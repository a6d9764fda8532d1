"""The whole fidelity study: readings and regime maps, in one pool of worker processes.

Every reading and every regime map (one per area unit) is an independent task;
with ``jobs`` > 1 they run in that many processes (the compiled model is loaded from
numba's cache in each), longest first so the pool drains evenly.
"""
from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from .fidelity_readings import Reading
from .fidelity_regime import AREA_SCALES, RegimeMap, regime_map
from .fidelity_runner import FitBudget, Progress, ReadingResult, progress_line, run_reading


@dataclass(frozen=True)
class FidelityStudy:
    """What the study found.

    :param readings: one result per reading, in the readings' order.
    :param maps: the regime maps (one per area unit), or None when not run.
    :param wall_s: wall time [s].
    :param jobs: worker processes used.
    """

    readings: tuple[ReadingResult, ...]
    maps: tuple[RegimeMap, ...] | None
    wall_s: float
    jobs: int


def _cost(reading: Reading) -> int:
    """A rough order of the work: fits with more free values first."""
    if reading.not_evaluated:
        return 0
    return 1 + reading.fit + reading.fit_dead_zone


def run_study(readings: Sequence[Reading], budget: FitBudget = FitBudget(), *,
              with_maps: bool = True, jobs: int = 1,
              progress: Progress | None = None) -> FidelityStudy:
    """Run the readings and (optionally) the regime maps.

    :param readings: the readings, in report order.
    :param budget: each fit's search budget.
    :param with_maps: also compute the regime map at each area unit.
    :param jobs: worker processes, >= 1 (1 = in this process).
    :param progress: called with one line per task started or finished.
    """
    began = time.perf_counter()
    total = len(readings) + (len(AREA_SCALES) if with_maps else 0)
    results: dict[int, ReadingResult] = {}
    maps: dict[float, RegimeMap] = {}

    def report_map(done: int, scale: float) -> None:
        if progress:
            progress(f'[{done}/{total}] regime map at {1e-4 * scale:g} m^2 '
                     f'({time.perf_counter() - began:.0f} s since start)')

    if jobs <= 1:
        for i, reading in enumerate(readings):
            if progress:
                progress(f'[{i + 1}/{total}] {reading.name} ...')
            results[i] = run_reading(reading, budget)
            if progress:
                progress(progress_line(i + 1, total, results[i], began))
        if with_maps:
            for k, scale in enumerate(AREA_SCALES):
                maps[scale] = regime_map(scale)
                report_map(len(readings) + k + 1, scale)
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {}
            if with_maps:
                for scale in AREA_SCALES:
                    futures[pool.submit(regime_map, scale)] = ('map', scale)
            order = sorted(range(len(readings)), key=lambda i: -_cost(readings[i]))
            for i in order:
                futures[pool.submit(run_reading, readings[i], budget)] = ('reading', i)
            if progress:
                progress(f'{total} tasks in {jobs} processes ...')
            for done, future in enumerate(as_completed(futures), start=1):
                kind, key = futures[future]
                if kind == 'map':
                    maps[key] = future.result()
                    report_map(done, key)
                else:
                    results[key] = future.result()
                    if progress:
                        progress(progress_line(done, total, results[key], began))
    return FidelityStudy(tuple(results[i] for i in range(len(readings))),
                         tuple(maps[s] for s in AREA_SCALES) if with_maps else None,
                         time.perf_counter() - began, jobs)
