"""Run readings of the paper against its Table IV: fit, simulate the L9, analyse.

For each :class:`~.fidelity_readings.Reading`:

1. its base parameters (the paper preset with the reading's changes, or a preset as
   it stands);
2. if it fits: the lost values (viscous, Coulomb, break-away, and a dead zone where
   the reading has one) fitted to Table IV by :func:`pneu_twin.calibration.calibrate`
   inside the physical bounds of the reading's bores
   (:func:`.fidelity_plausibility.friction_bounds`);
3. the nine L9 trials simulated through the calibration's residual path
   (:func:`pneu_twin.calibration.residuals.simulate_points`, one
   :func:`~pneu_twin.model.closed_loop.simulate_batch` call), so a fitted reading is
   evaluated exactly as it was fitted, and a preset exactly as ``pneu simulate`` runs
   it at those sizes;
4. settling times of X, RMS error, Taguchi optimum, factor ranking, F of P1 (the
   paper's numeric-covariate ANOVA), stick intervals, plausibility.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..calibration import (FitOptions, calibrate, resolve_free, table_reference)
from ..calibration.reference_data import Reference
from ..calibration.residuals import simulate_points
from ..model.params import ParameterError, PlantParams, load_params
from .sizes import FACTORS, paper_trials
from .fidelity_metrics import rms_error_s, settling_time_s, trial_sticks
from .fidelity_plausibility import (DEAD_ZONE_BOUNDS_V, DesignBores, design_bores,
                                    friction_bounds, judge)
from .fidelity_readings import BASE_PRESET, DEAD_ZONE_FIELD, Reading, area_scale_of, set_parameter
from .table_csv import paper_table_iv_path, read_taguchi_csv

Progress = Callable[[str], None]


def table_iv_s() -> list[float]:
    """The paper's Table IV settling times [s], in trial order."""
    table = read_taguchi_csv(paper_table_iv_path())
    return [float(np.mean(r)) for r in table.responses]


@dataclass(frozen=True)
class FitBudget:
    """How hard each reading's fit searches (:class:`pneu_twin.calibration.FitOptions`).

    :param starts: Latin-hypercube points of the global stage (the start included).
    :param refine: best starts refined by least squares.
    :param max_nfev: residual evaluations per local fit.
    :param seed: seed of the Latin hypercube.
    """

    starts: int = 12
    refine: int = 1
    max_nfev: int = 4
    seed: int = 0

    def options(self) -> FitOptions:
        return FitOptions(starts=self.starts, refine=self.refine, max_nfev=self.max_nfev,
                          profile_points=0, seed=self.seed)


@dataclass(frozen=True)
class ReadingResult:
    """What one reading gives (module docs); None fields for a reading not evaluated.

    :param name: the reading.
    :param summary: what it reads.
    :param params: the values that define it [SI] (mapping and fitted values).
    :param settling_times_s: X's settling time per trial [s], None = not settled.
    :param rmse_s: RMS error against Table IV [s] (not settled counts as the duration).
    :param unsettled: trials that do not settle.
    :param optimum: Taguchi optimum levels (P1..P4).
    :param ranking: factors in Taguchi rank order (largest S/N Delta first).
    :param f_p1: F of P1 in the numeric-covariate ANOVA (the paper's Table VI).
    :param p1_effect_s: mean settling time at P1 level 3 minus level 1 [s].
    :param sticks: stick intervals summed over both axes and the nine trials.
    :param sticks_per_trial: the same per trial.
    :param plausible: whether the values are physically plausible.
    :param why: the reasons (or why not evaluated).
    :param fit: the calibration's summary, or None without a fit.
    :param wall_s: wall time of this reading [s].
    """

    name: str
    summary: str
    params: dict[str, Any]
    settling_times_s: list[float | None] | None
    rmse_s: float | None
    unsettled: int | None
    optimum: list[int] | None
    ranking: list[str] | None
    f_p1: float | None
    p1_effect_s: float | None
    sticks: int | None
    sticks_per_trial: list[int] | None
    plausible: bool | None
    why: str
    fit: dict[str, Any] | None = None
    wall_s: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)
    fitted_params: PlantParams | None = None

    def to_dict(self) -> dict[str, Any]:
        out = {'name': self.name, 'summary': self.summary, 'params': self.params,
               'settling_times_s': self.settling_times_s, 'rmse_s': self.rmse_s,
               'unsettled': self.unsettled, 'optimum': self.optimum, 'ranking': self.ranking,
               'f_p1': self.f_p1, 'p1_effect_s': self.p1_effect_s, 'sticks': self.sticks,
               'sticks_per_trial': self.sticks_per_trial, 'plausible': self.plausible,
               'why': self.why, 'fit': self.fit, 'wall_s': self.wall_s}
        out.update(self.extra)
        return out


def reading_reference(area_scale: float) -> Reference:
    """Table IV as a calibration reference at one area unit (0 -> 100 mm, 5 s, 2 %)."""
    return table_reference(paper_trials(), table_iv_s(), name='paper Table IV',
                           area_scale=area_scale)


def _values(params: PlantParams, area_scale: float) -> dict[str, Any]:
    cyl = params.cylinder_a
    out: dict[str, Any] = {
        'area_unit_m2': 1e-4 * area_scale,
        'sonic_conductance_m3_s_pa': cyl.valve.sonic_conductance_m3_s_pa,
        'gain_v_per_m': params.control.gain_v_per_m,
        'seal_term': params.options.seal_term,
        'initial_pressure_pa': params.initial.pressure_pa,
        'viscous_n_s_m': cyl.friction.viscous_n_s_m,
        'coulomb_n': cyl.friction.coulomb_n,
        'breakaway_n': cyl.friction.breakaway_n,
    }
    if hasattr(cyl.valve, DEAD_ZONE_FIELD):
        out[DEAD_ZONE_FIELD] = getattr(cyl.valve, DEAD_ZONE_FIELD)
    return out


def _clip_into(params: PlantParams, bounds: dict[str, tuple[float, float]]) -> PlantParams:
    """Start values inside the fit bounds: the base's value where it lies inside, else
    the nearer bound (a start, not a result: the fit moves it)."""
    for name, (low, high) in bounds.items():
        parts = name.split('.')
        value = float(getattr(getattr(params.cylinder_a, parts[0]), parts[1]))
        params = set_parameter(params, name, min(max(value, low), high))
    return params


def fit_reading(reading: Reading, base: PlantParams, bores: DesignBores,
                budget: FitBudget) -> tuple[PlantParams, dict[str, Any]]:
    """Fit the reading's lost values to Table IV inside the bores' physical bounds.

    :returns: the fitted parameters and a summary of the fit (for the JSON).
    """
    bounds = friction_bounds(bores)
    if reading.fit_dead_zone:
        bounds[f'valve.{DEAD_ZONE_FIELD}'] = DEAD_ZONE_BOUNDS_V
    start = _clip_into(base, bounds)
    free = resolve_free(list(bounds), start, bounds)
    result = calibrate(reading_reference(reading.area_scale), start, free, budget.options())
    summary = {'free': {p.name: {'value': p.value, 'bounds': [p.low, p.high],
                                 'at_bound': _at_bound(p.value, p.low, p.high)}
                        for p in result.parameters},
               'rmse_s': result.rms, 'start_rmse_s': result.start_rms,
               'simulations': result.simulations, 'wall_s': result.wall_time_s}
    return replace(result.fitted_params, name=reading.name), summary


def _at_bound(value: float, low: float, high: float) -> bool:
    return min(value - low, high - value) <= 0.01 * (high - low)


def simulate_trials(params: PlantParams, area_scale: float) -> list:
    """The nine L9 trials of ``params`` at ``area_scale``, one batch, the fit's code path."""
    return simulate_points(reading_reference(area_scale), params, (), [[]])[0]


def _taguchi(times: list[float | None], duration_s: float) -> dict[str, Any]:
    from .taguchi import analyse_taguchi
    responses = [duration_s if t is None else t for t in times]
    analysis = analyse_taguchi(paper_trials(), responses)
    order = sorted(range(len(FACTORS)), key=lambda j: (analysis.sn_table.rank[j], j))
    p1_means = analysis.mean_table.level_means[0]
    return {'optimum': list(analysis.optimal_levels),
            'ranking': [FACTORS[j] for j in order],
            'f_p1': analysis.numeric_anova.factors[0].f_value,
            'p1_effect_s': float(p1_means[2] - p1_means[0]),
            'p1_means_s': list(p1_means)}


def evaluate(name: str, summary: str, params: PlantParams, area_scale: float,
             fit: dict[str, Any] | None = None, began: float | None = None,
             mapping: dict[str, Any] | None = None) -> ReadingResult:
    """Simulate and analyse one parameter set at the L9 sizes (steps 3-4 of the module)."""
    began = time.perf_counter() if began is None else began
    results = simulate_trials(params, area_scale)
    times = [settling_time_s(r) for r in results]
    duration = results[0].scenario.duration_s
    sticks = [trial_sticks(r) for r in results]
    taguchi = _taguchi(times, duration)
    plausible, why = judge(params, design_bores(params, area_scale))
    if fit is not None:
        edges = [n for n, v in fit['free'].items() if v['at_bound']]
        if edges:
            why += '; at a fit bound (the data push further): ' + ', '.join(edges)
    values = _values(params, area_scale)
    if mapping:
        values = {**mapping, **values}
    return ReadingResult(
        name=name, summary=summary, params=values,
        settling_times_s=times, rmse_s=rms_error_s(times, table_iv_s(), duration),
        unsettled=sum(t is None for t in times), optimum=taguchi['optimum'],
        ranking=taguchi['ranking'], f_p1=taguchi['f_p1'], p1_effect_s=taguchi['p1_effect_s'],
        sticks=int(sum(sticks)), sticks_per_trial=sticks, plausible=plausible, why=why,
        fit=fit, wall_s=time.perf_counter() - began,
        extra={'p1_means_s': taguchi['p1_means_s']}, fitted_params=params)


def not_evaluated(reading: Reading, extra: dict[str, Any] | None = None) -> ReadingResult:
    return ReadingResult(reading.name, reading.summary, reading.describe_changes(), None, None,
                         None, None, None, None, None, None, None, None,
                         'not evaluated: ' + reading.not_evaluated, extra=extra or {})


def run_reading(reading: Reading, budget: FitBudget = FitBudget()) -> ReadingResult:
    """Everything the study says about one reading (module docs)."""
    began = time.perf_counter()
    if reading.not_evaluated:
        extra = {}
        if reading.name == 'two-term':
            from .fidelity_two_term import two_term_stability
            extra['stability'] = two_term_stability(load_params(BASE_PRESET))
        return not_evaluated(reading, extra)
    try:
        base = reading.base()
    except ParameterError as error:   # a preset not written (yet), or refused
        return not_evaluated(replace(reading, not_evaluated=str(error)))
    if reading.preset is not None:
        scale = area_scale_of(base)
        return evaluate(reading.name, reading.summary, base, scale, began=began)
    fit = None
    params = base
    if reading.fit:
        params, fit = fit_reading(reading, base, design_bores(base, reading.area_scale), budget)
    return evaluate(reading.name, reading.summary, params, reading.area_scale, fit, began,
                    mapping=reading.describe_changes())


def progress_line(index: int, total: int, result: ReadingResult, began: float) -> str:
    what = 'not evaluated' if result.rmse_s is None else \
        f'RMSE {result.rmse_s:.3f} s, optimum {"".join(map(str, result.optimum))}'
    return (f'[{index}/{total}] {result.name}: {what} ({result.wall_s:.1f} s; '
            f'{time.perf_counter() - began:.0f} s since start)')


def finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)
