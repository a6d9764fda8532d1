"""Smaller-is-better Taguchi analysis: S/N, response tables, optimum, prediction, ANOVA.

:func:`analyse_taguchi` is the entry point: ``pneu doe`` calls it with the levels it
ran and the settling times it measured; ``pneu taguchi`` calls it with a CSV table.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pyDOE3
from scipy.stats import rankdata

from .anova import categorical_anova, numeric_covariate_anova, smallest_factor
from .l9 import L9_LEVEL_COUNT, NotOrthogonalError, find_orthogonality_violation
from .taguchi_results import ResponseTable, TaguchiAnalysis, TaguchiPrediction

_DELTA_TIE_DECIMALS = 9
"""Deltas equal to this many decimals share a rank: level means are sums of the same
numbers in another order, so exact float equality would split true ties."""


def smaller_is_better_sn_db(runs: Sequence[float] | np.ndarray) -> float:
    """Smaller-is-better S/N ratio of one trial: ``-10 log10(mean(y^2))`` [dB].

    :param runs: the trial's repeated responses (one or more), finite and > 0, in any
        unit (the S/N of settling times in s is in dB re 1 s).
    :raises ValueError: no runs, or a run that is not finite and positive.
    """
    values = np.asarray(runs, dtype=float).reshape(-1)
    if values.size == 0:
        raise ValueError('a trial needs at least one run')
    if not np.all(np.isfinite(values) & (values > 0)):
        raise ValueError(f'responses must be finite and > 0, got {values.tolist()}')
    return float(pyDOE3.compute_snr(values, pyDOE3.TaguchiObjective.SMALLER_IS_BETTER))


def response_table(per_trial: np.ndarray, design: np.ndarray, level_count: int,
                   factor_names: Sequence[str], quantity: str) -> ResponseTable:
    """Mean of a per-trial quantity at each level of each factor, with Delta and Rank.

    Minitab's convention: Delta = largest minus smallest level mean; rank 1 = the
    largest Delta.

    :param per_trial: one value per trial (e.g. S/N [dB] or mean response).
    :param design: int array (trials, factors), levels 1..``level_count``.
    :param level_count: levels per factor.
    :param factor_names: labels of the design columns.
    :param quantity: what ``per_trial`` is, with its unit, for the table's title.
    """
    level_means = tuple(
        tuple(float(np.mean(per_trial[design[:, column] == level]))
              for level in range(1, level_count + 1))
        for column in range(design.shape[1]))
    delta = tuple(max(means) - min(means) for means in level_means)
    rank = rankdata(-np.round(delta, _DELTA_TIE_DECIMALS), method='min')
    return ResponseTable(quantity=quantity, factor_names=tuple(factor_names),
                         level_means=level_means, delta=delta,
                         rank=tuple(int(value) for value in rank))


def additive_prediction(levels: Sequence[int], sn_table: ResponseTable, mean_table: ResponseTable,
                        overall_sn_db: float, overall_mean: float,
                        design: np.ndarray) -> TaguchiPrediction:
    """Taguchi's additive model at a combination of levels, for S/N and for the response.

    :param levels: 1-based level of each factor.
    :param sn_table: response table of the S/N ratio [dB].
    :param mean_table: response table of the mean response.
    :param overall_sn_db: mean S/N over all trials [dB].
    :param overall_mean: mean response over all trials.
    :param design: the design, to tell whether these levels already ran.
    """
    sn_db = overall_sn_db + sum(means[level - 1] - overall_sn_db
                                for means, level in zip(sn_table.level_means, levels))
    response = overall_mean + sum(means[level - 1] - overall_mean
                                  for means, level in zip(mean_table.level_means, levels))
    matches = np.flatnonzero(np.all(design == np.asarray(levels), axis=1))
    return TaguchiPrediction(levels=tuple(int(level) for level in levels), sn_db=float(sn_db),
                             response=float(response), response_from_sn=10.0 ** (-sn_db / 20.0),
                             trial_in_design=int(matches[0]) + 1 if matches.size else None)


def _design_array(design_levels: Sequence[Sequence[int]] | np.ndarray) -> np.ndarray:
    design = np.asarray(design_levels)
    if design.ndim != 2:
        raise ValueError(f'design_levels must be trials x factors, got shape {design.shape}')
    if not np.all(np.equal(np.mod(design, 1), 0)):
        raise ValueError('design levels must be whole numbers')
    return design.astype(int)


def _runs_array(responses: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
                trial_count: int) -> np.ndarray:
    runs = np.asarray(responses, dtype=float)
    if runs.ndim == 1:
        runs = runs[:, np.newaxis]
    if runs.ndim != 2 or runs.shape[0] != trial_count or runs.shape[1] == 0:
        raise ValueError(f'responses must be one value or one equal-length list of runs per '
                         f'trial ({trial_count} trials), got shape {runs.shape}')
    bad = np.argwhere(~(np.isfinite(runs) & (runs > 0)))
    if bad.size:
        trial, run = (int(index) for index in bad[0])
        raise ValueError(f'trial {trial + 1}, run {run + 1}: response {runs[trial, run]} must be '
                         'finite and > 0')
    return runs


def analyse_taguchi(design_levels: Sequence[Sequence[int]] | np.ndarray,
                    responses: Sequence[float] | Sequence[Sequence[float]] | np.ndarray, *,
                    factor_names: Sequence[str] | None = None,
                    response_name: str = 'settling_time_s', response_unit: str = 's',
                    level_count: int = L9_LEVEL_COUNT) -> TaguchiAnalysis:
    """Smaller-is-better Taguchi analysis of a designed experiment.

    :param design_levels: one row per trial, one column per factor, levels
        1..``level_count``; must be an orthogonal array (e.g. :func:`.l9.l9_design`).
    :param responses: per trial either one measured response or a list of repeated
        runs (the same count for every trial), finite and > 0, in ``response_unit``.
    :param factor_names: labels of the design columns; default P1, P2, ...
    :param response_name: name of the response, for reports.
    :param response_unit: unit of the response, for reports (S/N is in dB re 1 unit).
    :param level_count: levels per factor.
    :raises NotOrthogonalError: the design is not an orthogonal array.
    :raises ValueError: shapes, levels or responses are unusable.
    """
    design = _design_array(design_levels)
    names = tuple(factor_names) if factor_names is not None else tuple(
        f'P{column + 1}' for column in range(design.shape[1]))
    if len(names) != design.shape[1] or len(set(names)) != len(names):
        raise ValueError(f'need {design.shape[1]} distinct factor names, got {list(names)}')
    violation = find_orthogonality_violation(design, level_count, names)
    if violation is not None:
        raise NotOrthogonalError(f'the design is not orthogonal: {violation}')
    runs = _runs_array(responses, design.shape[0])

    sn_db = np.array([smaller_is_better_sn_db(trial_runs) for trial_runs in runs])
    mean_response = runs.mean(axis=1)
    sn_table = response_table(sn_db, design, level_count, names, 'S/N ratio [dB]')
    mean_table = response_table(mean_response, design, level_count, names,
                                f'mean {response_name} [{response_unit}]')
    # Highest mean S/N is best; a tie goes to the lower level (argmax takes the first).
    optimal_levels = tuple(int(np.argmax(means)) + 1 for means in sn_table.level_means)
    prediction = additive_prediction(optimal_levels, sn_table, mean_table, float(sn_db.mean()),
                                     float(mean_response.mean()), design)
    categorical = categorical_anova(design, runs, names)
    pooled = (categorical_anova(design, runs, names, [smallest_factor(categorical)])
              if categorical.error.df == 0 and len(names) > 1 else None)
    return TaguchiAnalysis(
        response_name=response_name, response_unit=response_unit, factor_names=names,
        level_count=level_count,
        design_levels=tuple(tuple(int(level) for level in row) for row in design),
        responses=tuple(tuple(float(value) for value in row) for row in runs),
        sn_db=tuple(float(value) for value in sn_db),
        mean_response=tuple(float(value) for value in mean_response),
        sn_table=sn_table, mean_table=mean_table, optimal_levels=optimal_levels,
        prediction=prediction, numeric_anova=numeric_covariate_anova(design, runs, names),
        categorical_anova=categorical, categorical_anova_pooled=pooled)
