"""ANOVA of a designed experiment's response, two ways, via statsmodels OLS + anova_lm.

- Numeric covariates (the paper's Table VI, Minitab's regression ANOVA): each
  factor enters as its level number 1, 2, 3, a straight line with 1 DF, so only
  the linear part of its effect is counted; the curvature goes to the error.
- Categorical: each factor enters as ``C(level)`` with (levels - 1) DF, so its whole
  effect is counted.  An L9 with four 3-level factors then spends all 8 DF on the
  factors and leaves none for the error: the sums of squares and percent
  contributions stand, but there is no F.  :func:`categorical_anova` can pool named
  factors into the error (Taguchi's pooling, usually of the smallest SS) to get F
  for the rest; that F is conditional on the pooled factor being negligible.

Every run of every trial is one observation, so repeated runs add pure-error DF.
"""
from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence

import numpy as np
import pandas as pd
import statsmodels.formula.api as smf
from statsmodels.stats.anova import anova_lm

from .taguchi_results import AnovaRow, AnovaTable

_RESPONSE_COLUMN = 'response'


def _formula_name(column: int) -> str:
    # Factor labels may hold spaces or symbols a formula cannot parse, so the
    # formula uses f1, f2, ... and the table maps them back to the labels.
    return f'f{column + 1}'


def _long_frame(design: np.ndarray, runs: np.ndarray) -> pd.DataFrame:
    """One row per run: the trial's levels and that run's response."""
    runs_per_trial = runs.shape[1]
    frame = pd.DataFrame({_formula_name(column): np.repeat(design[:, column], runs_per_trial)
                          for column in range(design.shape[1])})
    frame[_RESPONSE_COLUMN] = runs.reshape(-1)
    return frame


def _ols(terms: Sequence[str], frame: pd.DataFrame):
    return smf.ols(f'{_RESPONSE_COLUMN} ~ ' + (' + '.join(terms) or '1'), frame).fit()


def _adjusted_ss_by_refit(terms: Sequence[str], frame: pd.DataFrame,
                          full_residual_ss: float) -> dict[str, float]:
    """Type II SS of a main-effects model: the rise in residual SS when a term is dropped.

    anova_lm(typ=2) refuses a saturated fit (its Wald test needs error DF); dropping
    each term and refitting gives the same sums of squares without one.
    """
    return {term: float(_ols([other for other in terms if other != term], frame).ssr)
            - full_residual_ss for term in terms}


def _anova_frames(terms: Sequence[str], frame: pd.DataFrame
                  ) -> tuple[pd.DataFrame, pd.DataFrame | None, dict[str, float], int]:
    """Type I table, type II table (None if saturated), type II SS per term, residual DF."""
    fit = _ols(terms, frame)
    residual_df = int(round(fit.df_resid))
    if residual_df == 0:
        with warnings.catch_warnings(), np.errstate(all='ignore'):
            # anova_lm divides by the zero error DF for F; those F are not used.
            warnings.simplefilter('ignore', RuntimeWarning)
            sequential = anova_lm(fit, typ=1)
        # A saturated fit leaves a residual of rounding noise (~1e-29); it is zero.
        return sequential, None, _adjusted_ss_by_refit(terms, frame, 0.0), residual_df
    sequential = anova_lm(fit, typ=1)
    adjusted = anova_lm(fit, typ=2)
    return sequential, adjusted, {term: float(adjusted.loc[term, 'sum_sq']) for term in terms}, \
        residual_df


def _as_float(value: object) -> float | None:
    number = float(value)  # type: ignore[arg-type]
    return number if np.isfinite(number) else None


def _percent(part_ss: float, total_ss: float) -> float:
    # Identical responses have no variation to share out: every share is 0 %.
    return 100.0 * part_ss / total_ss if total_ss > 0 else 0.0


def _table(model: str, formula_terms: Sequence[str], labels: Sequence[str], frame: pd.DataFrame,
           pooled: tuple[str, ...], note: str) -> AnovaTable:
    sequential, adjusted, adjusted_ss, residual_df = _anova_frames(formula_terms, frame)
    responses = frame[_RESPONSE_COLUMN].to_numpy()
    total_ss = float(np.sum((responses - responses.mean()) ** 2))
    rows = []
    for term, label in zip(formula_terms, labels):
        df = int(round(sequential.loc[term, 'df']))
        seq_ss = float(sequential.loc[term, 'sum_sq'])
        rows.append(AnovaRow(
            source=label, df=df, seq_ss=seq_ss, adj_ss=adjusted_ss[term],
            adj_ms=adjusted_ss[term] / df if df else None,
            f_value=_as_float(adjusted.loc[term, 'F']) if adjusted is not None else None,
            p_value=_as_float(adjusted.loc[term, 'PR(>F)']) if adjusted is not None else None,
            contribution_percent=_percent(seq_ss, total_ss)))
    error_ss = float(sequential.loc['Residual', 'sum_sq']) if residual_df else 0.0
    error = AnovaRow(source='Error', df=residual_df, seq_ss=error_ss, adj_ss=error_ss,
                     adj_ms=error_ss / residual_df if residual_df else None, f_value=None,
                     p_value=None, contribution_percent=_percent(error_ss, total_ss))
    return AnovaTable(model=model, factors=tuple(rows), error=error, total_df=len(responses) - 1,
                      total_ss=total_ss, pooled_into_error=pooled, note=note)


def numeric_covariate_anova(design: np.ndarray, runs: np.ndarray,
                            factor_names: Sequence[str]) -> AnovaTable:
    """ANOVA with each factor a numeric covariate (its level number), 1 DF each.

    This is how the paper's Minitab run treated the factors (Table VI).

    :param design: int array (trials, factors), levels 1..L.
    :param runs: float array (trials, runs per trial) of the response.
    :param factor_names: labels of the design columns.
    """
    terms = [_formula_name(column) for column in range(design.shape[1])]
    return _table('factors as numeric covariates (level number, 1 DF each), sequential SS',
                  terms, factor_names, _long_frame(design, runs), pooled=(),
                  note='a covariate counts only the linear trend over the levels; '
                       'curvature goes to the error')


def categorical_anova(design: np.ndarray, runs: np.ndarray, factor_names: Sequence[str],
                      pooled_factors: Sequence[str] = ()) -> AnovaTable:
    """ANOVA with each factor categorical, (levels - 1) DF each.

    :param design: int array (trials, factors), levels 1..L.
    :param runs: float array (trials, runs per trial) of the response.
    :param factor_names: labels of the design columns.
    :param pooled_factors: labels of factors to leave out of the model, so their SS
        and DF join the error.
    """
    unknown = set(pooled_factors) - set(factor_names)
    if unknown:
        raise ValueError(f'cannot pool unknown factors {sorted(unknown)}; '
                         f'factors: {list(factor_names)}')
    kept = [column for column, name in enumerate(factor_names) if name not in pooled_factors]
    if not kept:
        raise ValueError('cannot pool every factor: at least one must stay in the model')
    pooled = tuple(name for name in factor_names if name in pooled_factors)
    table = _table('factors categorical ((levels - 1) DF each), sequential SS',
                   [f'C({_formula_name(column)})' for column in kept],
                   [factor_names[column] for column in kept], _long_frame(design, runs),
                   pooled=pooled, note='')
    if pooled:
        note = (f'{", ".join(pooled)} pooled into the error; F is valid only if the pooled '
                'effect is negligible')
    elif table.error.df == 0:
        note = 'saturated: no error degrees of freedom, so no F; SS and % contribution only'
    else:
        note = ''
    return dataclasses.replace(table, note=note)


def smallest_factor(table: AnovaTable) -> str:
    """The factor with the smallest sequential SS: the usual candidate for pooling.

    :param table: an ANOVA table with at least one factor.
    """
    return min(table.factors, key=lambda row: row.seq_ss).source
