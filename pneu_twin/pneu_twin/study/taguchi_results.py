"""Frozen results of a Taguchi analysis, each convertible to plain data and JSON.

Every number is a plain float or int (never numpy scalars) and "not defined" is None
(never NaN), so ``to_json()`` always writes strict JSON that any reader accepts.
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Any


class _JsonExport:
    """``to_dict()`` and ``to_json()`` for the frozen result dataclasses below."""

    def to_dict(self) -> dict[str, Any]:
        """The result as nested dicts, lists and plain numbers."""
        return dataclasses.asdict(self)  # type: ignore[call-overload]

    def to_json(self, indent: int | None = 2) -> str:
        """The result as strict JSON (``allow_nan=False``: undefined values are null).

        :param indent: JSON indentation in spaces, None for one line.
        """
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)


@dataclass(frozen=True)
class ResponseTable(_JsonExport):
    """Mean of one quantity at each level of each factor (Minitab's response table).

    :param quantity: what is averaged, with its unit, e.g. ``'S/N ratio [dB]'``.
    :param factor_names: factor labels, in design column order.
    :param level_means: ``level_means[factor][level - 1]``, in the quantity's unit.
    :param delta: per factor, largest minus smallest level mean (Minitab's Delta).
    :param rank: per factor, 1 = largest Delta; equal Deltas share the lower rank.
    """

    quantity: str
    factor_names: tuple[str, ...]
    level_means: tuple[tuple[float, ...], ...]
    delta: tuple[float, ...]
    rank: tuple[int, ...]


@dataclass(frozen=True)
class AnovaRow(_JsonExport):
    """One source of an ANOVA table (a factor, or the error).

    Sums of squares are in the response's unit squared (s^2 for settling time).

    :param source: factor label, or ``'Error'``.
    :param df: degrees of freedom.
    :param seq_ss: sequential (type I) sum of squares, factors entered in column order.
    :param adj_ss: adjusted sum of squares (type II; equal to Minitab's type III for
        a main-effects model); equals ``seq_ss`` in an orthogonal design.
    :param adj_ms: ``adj_ss / df``; None when df is 0.
    :param f_value: ``adj_ms / error adj_ms``; None for the error row and whenever
        the error has no degrees of freedom.
    :param p_value: upper tail of the F distribution at ``f_value``; None likewise.
    :param contribution_percent: ``seq_ss`` as a percentage of the total SS.
    """

    source: str
    df: int
    seq_ss: float
    adj_ss: float
    adj_ms: float | None
    f_value: float | None
    p_value: float | None
    contribution_percent: float


@dataclass(frozen=True)
class AnovaTable(_JsonExport):
    """An ANOVA of the response over the design's factors.

    :param model: how the factors entered the model, in words.
    :param factors: one row per factor left in the model, in column order.
    :param error: the residual row (including any pooled factors).
    :param total_df: runs minus one.
    :param total_ss: total corrected sum of squares [response unit^2].
    :param pooled_into_error: factors left out of the model so that their sum of
        squares and degrees of freedom form (part of) the error.
    :param note: caveats a reader needs, e.g. why there is no F.
    """

    model: str
    factors: tuple[AnovaRow, ...]
    error: AnovaRow
    total_df: int
    total_ss: float
    pooled_into_error: tuple[str, ...]
    note: str


@dataclass(frozen=True)
class TaguchiPrediction(_JsonExport):
    """Taguchi's additive prediction at a combination of levels.

    prediction = overall mean + sum over factors of (mean at the chosen level -
    overall mean), for the S/N ratio and for the response separately.

    :param levels: the chosen level of each factor (1-based).
    :param sn_db: predicted S/N ratio [dB].
    :param response: predicted mean response [response unit].
    :param response_from_sn: the root-mean-square response the predicted S/N implies,
        ``10 ** (-sn_db / 20)`` [response unit].
    :param trial_in_design: the 1-based trial that already ran at these levels, or None.
    """

    levels: tuple[int, ...]
    sn_db: float
    response: float
    response_from_sn: float
    trial_in_design: int | None


@dataclass(frozen=True)
class TaguchiAnalysis(_JsonExport):
    """The whole smaller-is-better Taguchi analysis of one designed experiment.

    :param response_name: name of the response, e.g. ``'settling_time_s'``.
    :param response_unit: its unit, e.g. ``'s'``.
    :param factor_names: factor labels, in design column order.
    :param level_count: levels per factor (3 for an L9).
    :param design_levels: the design, one tuple of 1-based levels per trial.
    :param responses: measured runs, one tuple per trial (equal run counts).
    :param sn_db: smaller-is-better S/N ratio per trial [dB].
    :param mean_response: mean of each trial's runs [response unit].
    :param sn_table: response table of the S/N ratio.
    :param mean_table: response table of the mean response.
    :param optimal_levels: per factor, the level with the highest mean S/N.
    :param prediction: additive prediction at ``optimal_levels``.
    :param numeric_anova: factors as numeric covariates, 1 DF each (the paper's Table VI).
    :param categorical_anova: factors categorical, (levels - 1) DF each.
    :param categorical_anova_pooled: the categorical ANOVA with the factor of smallest
        SS pooled into the error; only when ``categorical_anova`` has no error DF.
    """

    response_name: str
    response_unit: str
    factor_names: tuple[str, ...]
    level_count: int
    design_levels: tuple[tuple[int, ...], ...]
    responses: tuple[tuple[float, ...], ...]
    sn_db: tuple[float, ...]
    mean_response: tuple[float, ...]
    sn_table: ResponseTable
    mean_table: ResponseTable
    optimal_levels: tuple[int, ...]
    prediction: TaguchiPrediction
    numeric_anova: AnovaTable
    categorical_anova: AnovaTable
    categorical_anova_pooled: AnovaTable | None
