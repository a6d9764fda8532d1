"""The analysis of a robust-design study's responses (ROS-free, no engine): the
smaller-is-better S/N of each trial over its outer runs, the Taguchi analysis, the
ANOVA of the S/N, the robust optimum, and the confirmation of candidate sizes.

Used by :mod:`.robust_study`, which runs the sweeps; here only arrays of settling
times [s] come in.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:   # annotations only: statsmodels loads when the analysis runs
    from .taguchi_results import AnovaTable, TaguchiAnalysis

FACTOR_NAMES = ('P1', 'P2', 'P3', 'P4')
PAPER_OPTIMUM = (3, 3, 1, 2)
"""The paper's nominal (noise-free) optimum, Table V."""


@dataclass(frozen=True)
class Confirmation:
    """A size combination run under every noise condition.

    :param label: why it was run (robust optimum, fastest on average, paper's optimum).
    :param levels: levels of P1..P4.
    :param settling_times_s: response per outer run [s] (censored runs at the duration).
    :param settled: per outer run.
    :param sn_db: smaller-is-better S/N over the outer runs [dB].
    :param mean_s: mean response [s]; ``std_s`` sample standard deviation [s];
        ``worst_s`` largest response [s].
    :param predicted_sn_db: Taguchi's additive prediction of the S/N [dB].
    :param predicted_mean_s: additive prediction of the mean [s].
    :param trial_in_design: the L9 trial with these levels, or None.
    """

    label: str
    levels: tuple[int, ...]
    settling_times_s: tuple[float, ...]
    settled: tuple[bool, ...]
    sn_db: float
    mean_s: float
    std_s: float
    worst_s: float
    predicted_sn_db: float
    predicted_mean_s: float
    trial_in_design: int | None



def _sn(row: Sequence[float]) -> float:
    from .taguchi import smaller_is_better_sn_db
    return smaller_is_better_sn_db(row)


def _std(values: np.ndarray) -> float:
    return float(np.std(values, ddof=1)) if values.size > 1 else 0.0


def _sn_anova(design: np.ndarray, sn: np.ndarray) -> dict[str, AnovaTable | None]:
    """ANOVA of the per-trial S/N: one value per trial, so categorical is saturated."""
    from .anova import categorical_anova, numeric_covariate_anova, smallest_factor

    runs = sn[:, np.newaxis]
    categorical = categorical_anova(design, runs, FACTOR_NAMES)
    return {'numeric': numeric_covariate_anova(design, runs, FACTOR_NAMES),
            'categorical': categorical,
            'categorical_pooled': categorical_anova(design, runs, FACTOR_NAMES,
                                                    [smallest_factor(categorical)])}


@dataclass(frozen=True)
class OuterAnalysis:
    """The analysis of an inner x outer table of responses.

    :param analysis: the Taguchi analysis (S/N over each trial's outer runs; response
        tables; ANOVA of the response with every run an observation).
    :param sn_anova: ANOVA of the per-trial S/N: ``numeric``, ``categorical``
        (saturated: no F) and ``categorical_pooled`` (smallest factor pooled).
    :param std_s: sample standard deviation of each trial's outer runs [s].
    :param optimum: the robust optimum: per factor the level of highest mean S/N.
    :param fastest: per factor the level of lowest mean response.
    """

    analysis: TaguchiAnalysis
    sn_anova: dict[str, AnovaTable | None]
    std_s: tuple[float, ...]
    optimum: tuple[int, ...]
    fastest: tuple[int, ...]


def analyse_outer_responses(design: np.ndarray, y: np.ndarray) -> OuterAnalysis:
    """Analyse responses ``y`` (trials x outer runs, > 0) of the inner array ``design``.

    :param design: int array (trials, 4), levels 1-3 (the L9).
    :param y: responses [s], one row per trial, one column per outer run.
    """
    from .taguchi import analyse_taguchi

    analysis = analyse_taguchi(design, y, factor_names=FACTOR_NAMES)
    fastest = tuple(int(np.argmin(means)) + 1 for means in analysis.mean_table.level_means)
    return OuterAnalysis(analysis, _sn_anova(design, np.asarray(analysis.sn_db)),
                         tuple(_std(row) for row in np.asarray(y, dtype=float)),
                         tuple(analysis.optimal_levels), fastest)


def confirmation_candidates(optimum: tuple[int, ...], fastest: tuple[int, ...]
                            ) -> list[tuple[str, tuple[int, ...]]]:
    """The size combinations to confirm, each once, labelled with every reason to run it:
    the robust optimum, the fastest on average, the paper's nominal optimum."""
    out: list[tuple[str, tuple[int, ...]]] = []
    for label, levels in (('robust optimum (highest mean S/N)', optimum),
                          ('fastest on average (lowest mean settling time)', fastest),
                          ("paper's nominal optimum", PAPER_OPTIMUM)):
        for index, (other, known) in enumerate(out):
            if known == levels:
                out[index] = (f'{other}; {label}', known)
                break
        else:
            out.append((label, levels))
    return out



def confirm(label: str, levels: Sequence[int], responses_s: Sequence[float],
            settled: Sequence[bool], found: OuterAnalysis, y: np.ndarray,
            design: np.ndarray) -> Confirmation:
    """A :class:`Confirmation` of ``levels`` from its outer runs, beside Taguchi's
    additive prediction from the inner array's analysis.

    :param responses_s: settling time of each outer run [s] (censored at the duration).
    :param settled: per outer run.
    :param found: the analysis of the inner array (:func:`analyse_outer_responses`).
    :param y: the inner array's responses [s] (trials x outer runs).
    :param design: the inner array's levels (trials x 4).
    """
    from .taguchi import additive_prediction

    analysis = found.analysis
    row = np.asarray(responses_s, dtype=float)
    prediction = additive_prediction(levels, analysis.sn_table, analysis.mean_table,
                                     float(np.mean(analysis.sn_db)), float(np.mean(y)), design)
    return Confirmation(label, tuple(levels), tuple(float(v) for v in row),
                        tuple(bool(v) for v in settled), _sn(row), float(row.mean()),
                        _std(row), float(row.max()), prediction.sn_db, prediction.response,
                        prediction.trial_in_design)
