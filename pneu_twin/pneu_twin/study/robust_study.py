"""Robust design: the L9 of the sizes (inner array) run under every noise condition
(outer array), smaller-is-better S/N over the outer runs, response tables, ANOVA of
S/N and of the mean, the robust optimum, and confirmation runs.  No argparse, no ROS.

Responses are settling times of X (2 % band by default) from the engine
(:mod:`pneu_twin.engine`: the code path of ``pneu simulate``).  A run that does not
settle within ``duration_s`` counts as ``duration_s`` (censored: a lower bound) and
is flagged, as ``pneu doe`` does; the S/N of a trial with censored runs is then an
upper bound of the true one.

Run order: run index = trial index x outer runs + outer run index (trial-major).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..engine.tasks import DEFAULT_BATCH_SIZE, RunSpec
from .robust_analysis import (PAPER_OPTIMUM, Confirmation, analyse_outer_responses, confirm,
                              confirmation_candidates)
from .robust_noise import DEFAULT_NOISE, NoiseError, NoiseSpec, OuterCondition

if TYPE_CHECKING:   # annotations only: the engine and the analysis load when used
    from ..engine.executors import Executor
    from ..engine.sweep import SweepProgress
    from ..model.params import PlantParams
    from .taguchi_results import AnovaTable, TaguchiAnalysis

INNER_ARRAYS = ('L9',)


@dataclass(frozen=True)
class RobustConfig:
    """What to run.

    :param params: base parameters, preset name or YAML file; the sizes replace its four.
    :param noise: noise file, preset name or YAML file.
    :param inner: inner array of the sizes (only ``L9``: the paper's).
    :param outer: outer array of the noise factors (``L4``, ``L8``, ``L9``).
    :param duration_s: simulated time of every run [s], > 0.
    :param band: settling band, fraction of the move, in (0, 1).
    :param out: resume folder: finished tasks are kept in ``out/tasks``; None: none.
    :param batch_size: runs per engine task.
    :param confirm: run the confirmation sweeps.
    """

    params: str = 'paper'
    noise: str = DEFAULT_NOISE
    inner: str = 'L9'
    outer: str = 'L9'
    duration_s: float = 5.0
    band: float = 0.02
    out: Path | None = None
    batch_size: int = DEFAULT_BATCH_SIZE
    confirm: bool = True


@dataclass(frozen=True)
class StudyPlan:
    """The study's inputs, checked, before anything runs."""

    base: PlantParams
    noise: NoiseSpec
    design: np.ndarray
    conditions: tuple[OuterCondition, ...]

    def runs_at(self, levels: Sequence[int], name: str, config: RobustConfig) -> list[RunSpec]:
        """One run per outer condition at the sizes ``levels``."""
        from .sizes import sized_params
        from .robust_noise import apply_noise

        sized = sized_params(self.base, levels, name)
        return [RunSpec(apply_noise(sized, c).to_dict(), c.move_m, config.duration_s,
                        config.band) for c in self.conditions]


def plan_study(config: RobustConfig) -> StudyPlan:
    """Load and check every input: parameters, noise file, arrays, reach of every move.

    :raises ParameterError: impossible base parameters (or made so by a noise level).
    :raises NoiseError: a bad noise file, array, duration, band or an unreachable move.
    """
    from ..model.params import ParameterError, load_params
    from .sizes import sized_params
    from .l9 import l9_design
    from .robust_noise import apply_noise, load_noise, outer_conditions

    if config.inner not in INNER_ARRAYS:
        raise NoiseError(f'--inner {config.inner!r} must be one of {", ".join(INNER_ARRAYS)}')
    if not (np.isfinite(config.duration_s) and 0.0 < config.duration_s <= 3600.0):
        raise NoiseError(f'--duration {config.duration_s!r} is outside the allowed range '
                         '(0, 3600] s')
    if not 0.0 < config.band < 1.0:
        raise NoiseError(f'--band {config.band!r} is outside the allowed range (0, 1)')
    base = load_params(config.params)
    spec = load_noise(config.noise)
    conditions = tuple(outer_conditions(spec, config.outer))
    design = l9_design()
    # Every level of every size occurs in the L9, so checking its nine trials checks
    # every combination a confirmation can ask for (reach depends on the strokes alone).
    for number, levels in enumerate(design, start=1):
        sized = sized_params(base, [int(v) for v in levels], f'trial-{number}')
        splitter = sized.splitter()
        for condition in conditions:
            try:
                splitter.check(condition.move_m)
                apply_noise(sized, condition)
            except ParameterError as error:
                raise NoiseError(f'{spec.source}: outer run {condition.run} makes trial '
                                 f'{number} impossible: {error}') from None
            except ValueError as error:
                raise NoiseError(f'{spec.source}: move_m = {condition.move_m!r} m is out of '
                                 f'reach of trial {number} (levels '
                                 f'{"".join(map(str, levels))}): {error} m') from None
    return StudyPlan(base, spec, design, conditions)



@dataclass(frozen=True)
class RobustResult:
    """Everything the study found; :meth:`to_dict` is ``robust.json``.

    Per-trial arrays follow the L9 order; per-run ones the outer array's.
    """

    config: RobustConfig
    noise: NoiseSpec
    engine: dict[str, Any]
    inner: tuple[tuple[int, ...], ...]
    outer: tuple[OuterCondition, ...]
    settling_times_s: tuple[tuple[float, ...], ...]
    settled: tuple[tuple[bool, ...], ...]
    sn_db: tuple[float, ...]
    mean_s: tuple[float, ...]
    std_s: tuple[float, ...]
    analysis: TaguchiAnalysis
    sn_anova: dict[str, AnovaTable | None]
    optimum: tuple[int, ...]
    fastest: tuple[int, ...]
    confirmations: tuple[Confirmation, ...]
    notes: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """Plain data: the issue's keys (inner, outer, settling_times_s, sn_db, mean_s,
        optimum, engine) and the rest of the analysis."""
        config = {f.name: getattr(self.config, f.name) for f in dataclasses.fields(self.config)}
        config['out'] = str(config['out']) if config['out'] is not None else None
        return _plain({
            'inner': [{'trial': n, 'levels': list(levels)}
                      for n, levels in enumerate(self.inner, start=1)],
            'outer': [c.to_dict() for c in self.outer],
            'settling_times_s': [list(row) for row in self.settling_times_s],
            'settled': [list(row) for row in self.settled],
            'sn_db': list(self.sn_db), 'mean_s': list(self.mean_s), 'std_s': list(self.std_s),
            'optimum': list(self.optimum), 'fastest_on_average': list(self.fastest),
            'paper_optimum': list(PAPER_OPTIMUM),
            'confirmations': [dataclasses.asdict(c) for c in self.confirmations],
            'analysis': self.analysis.to_dict(),
            'sn_anova': {key: (table.to_dict() if table is not None else None)
                         for key, table in self.sn_anova.items()},
            'noise': {'source': self.noise.source,
                      'factors': {f.name: list(f.levels) for f in self.noise.factors}},
            'config': config, 'notes': list(self.notes), 'engine': dict(self.engine),
        })


def _plain(value: Any) -> Any:
    """Tuples as lists, all the way down: the dict equals its JSON read back."""
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value



def run_robust(config: RobustConfig, executor: Executor, plan: StudyPlan | None = None,
               on_progress: Callable[[str, SweepProgress], None] | None = None
               ) -> RobustResult:
    """Run (or resume) the study on ``executor`` and analyse it.

    :param executor: an engine executor (:mod:`pneu_twin.engine.executors`).
    :param plan: the checked inputs (from :func:`plan_study`); planned here if None.
    :param on_progress: called with (stage name, :class:`~pneu_twin.engine.sweep.SweepProgress`).
    """
    from ..engine.store import TaskStore
    from ..engine.sweep import run_sweep

    plan = plan or plan_study(config)
    # A graph executor keeps its results apart from the offline ones (its own folder).
    store_name = getattr(executor, 'store_name', 'tasks')
    store = TaskStore(config.out / store_name) if config.out is not None else None
    report = (lambda stage: (lambda p: on_progress(stage, p))) if on_progress else (
        lambda stage: None)
    design = plan.design
    runs = [run for number, levels in enumerate(design, start=1)
            for run in plan.runs_at([int(v) for v in levels], f'trial-{number}', config)]
    outcomes = run_sweep(runs, executor, store, config.batch_size, report('sweep'))
    n_outer = len(plan.conditions)
    y = np.array([o.response_s for o in outcomes]).reshape(len(design), n_outer)
    settled = np.array([o.settled for o in outcomes]).reshape(len(design), n_outer)
    found = analyse_outer_responses(design, y)
    analysis, optimum, fastest = found.analysis, found.optimum, found.fastest

    confirmations: list[Confirmation] = []
    if config.confirm:
        candidates = confirmation_candidates(optimum, fastest)
        confirm_runs = [run for label, levels in candidates
                        for run in plan.runs_at(levels, 'levels-' + ''.join(map(str, levels)),
                                                config)]
        results = run_sweep(confirm_runs, executor, store, config.batch_size,
                            report('confirmation'))
        for index, (label, levels) in enumerate(candidates):
            chunk = results[index * n_outer:(index + 1) * n_outer]
            confirmations.append(confirm(label, levels, [o.response_s for o in chunk],
                                         [o.settled for o in chunk], found, y, design))
    notes = []
    censored = int((~settled).sum())
    if censored:
        notes.append(f'{censored} of {settled.size} runs did not settle within '
                     f'{config.duration_s:g} s: counted as {config.duration_s:g} s (censored, a '
                     'lower bound), so the S/N of their trials is an upper bound')
    return RobustResult(
        config=config, noise=plan.noise,
        engine={'kind': executor.kind, 'workers': executor.workers},
        inner=tuple(tuple(int(v) for v in row) for row in design),
        outer=plan.conditions,
        settling_times_s=tuple(tuple(float(v) for v in row) for row in y),
        settled=tuple(tuple(bool(v) for v in row) for row in settled),
        sn_db=tuple(analysis.sn_db), mean_s=tuple(analysis.mean_response),
        std_s=found.std_s, analysis=analysis, sn_anova=found.sn_anova, optimum=optimum,
        fastest=fastest, confirmations=tuple(confirmations), notes=tuple(notes))
