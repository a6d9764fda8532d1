"""The ROS-free Taguchi analysis against the paper's Tables III-VI and hand computations.

The paper's numbers below are typed from /work/shared/reference/paper-model.md (the
restated Tables III, IV and VI).  The independent checks compute the same
quantities with plain numpy from their definitions, not through the code under test.
"""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pyDOE3
import pytest
from scipy import stats

from pneu_twin.study.l9 import (NotOrthogonalError, find_orthogonality_violation, is_orthogonal,
                                l9_design)
from pneu_twin.study.taguchi_report import format_markdown_report
from pneu_twin.study.taguchi import analyse_taguchi, smaller_is_better_sn_db

# Table III: trial -> levels of P1..P4.
PAPER_TABLE_III = np.array([
    [1, 1, 1, 1], [1, 2, 2, 2], [1, 3, 3, 3],
    [2, 1, 2, 3], [2, 2, 3, 1], [2, 3, 1, 2],
    [3, 1, 3, 2], [3, 2, 1, 3], [3, 3, 2, 1]])
# Table IV: settling time [s] and S/N [dB] per trial.
PAPER_SETTLING_TIME_S = np.array([2.4, 2.5, 2.6, 2.4, 2.2, 1.8, 1.5, 1.2, 1.4])
PAPER_SN_DB = np.array([-7.60422, -7.9588, -8.29947, -7.60422, -6.84845, -5.10545,
                        -3.52183, -1.58362, -2.92256])
# Table V's conclusion: the optimal level of P1..P4.
PAPER_OPTIMAL_LEVELS = (3, 3, 1, 2)
# Table VI: source -> (DF, Seq SS [s^2], Adj MS [s^2], F); SS printed to 5 decimals, F to 4.
PAPER_TABLE_VI = {
    'P1': (1, 1.92667, 1.92667, 51.3778),
    'P2': (1, 0.04167, 0.04167, 1.1111),
    'P3': (1, 0.13500, 0.13500, 3.6000),
    'P4': (1, 0.00667, 0.00667, 0.1778),
}
PAPER_ERROR = (4, 0.15000, 0.03750)
PAPER_TOTAL = (8, 2.26000)


@pytest.fixture(scope='module')
def paper_analysis():
    return analyse_taguchi(PAPER_TABLE_III, PAPER_SETTLING_TIME_S)


def _agrees_to_printed_digits(value: float, printed: float, decimals: int) -> bool:
    """Whether ``value`` rounds to what the paper printed with ``decimals`` decimals."""
    return abs(value - printed) <= 0.5 * 10.0 ** -decimals + 1e-12


def _assert_4_significant_figures(value: float, printed: float) -> None:
    assert value == pytest.approx(printed, rel=5e-4), (value, printed)


def _categorical_ss_by_hand(levels: np.ndarray, observations: np.ndarray) -> float:
    """Between-level SS of one factor: sum over levels of count * (level mean - grand mean)^2."""
    grand = observations.mean()
    return float(sum(np.sum(levels == level) * (observations[levels == level].mean() - grand) ** 2
                     for level in np.unique(levels)))


# --- the L9 array ---------------------------------------------------------------------

def test_pydoe3_l9_plus_one_is_the_papers_table_iii_in_trial_order():
    assert np.array_equal(l9_design(), PAPER_TABLE_III)
    assert l9_design().dtype.kind == 'i'


def test_l9_design_is_a_copy_that_leaves_pydoe3_untouched():
    design = l9_design()
    design[:] = 0
    assert np.array_equal(pyDOE3.get_orthogonal_array('L9(3^4)') + 1, PAPER_TABLE_III)


# --- the orthogonality validator -------------------------------------------------------

def test_validator_accepts_l9_and_its_equivalents():
    rng = np.random.default_rng(6)
    assert is_orthogonal(PAPER_TABLE_III)
    reordered = PAPER_TABLE_III[rng.permutation(9)][:, rng.permutation(4)]
    relabelled = np.array([3, 1, 2])[reordered - 1]
    assert find_orthogonality_violation(relabelled) is None
    assert is_orthogonal(np.vstack([PAPER_TABLE_III, PAPER_TABLE_III]))
    assert is_orthogonal(pyDOE3.fullfact([3, 3, 3, 3]).astype(int) + 1)


def test_validator_rejects_a_column_with_unequal_level_counts():
    broken = PAPER_TABLE_III.copy()
    broken[8, 3] = 2  # trial 9's P4 from 1 to 2: P4 has levels 1, 2, 3 = 2, 4, 3 times
    message = find_orthogonality_violation(broken)
    assert not is_orthogonal(broken)
    assert message is not None and 'P4' in message and 'equally often' in message


def test_validator_rejects_balanced_columns_with_unbalanced_pairs():
    broken = PAPER_TABLE_III.copy()
    broken[[0, 1], 3] = broken[[1, 0], 3]  # swap P4 of trials 1 and 2: counts stay 3, 3, 3
    assert all(np.sum(broken[:, 3] == level) == 3 for level in (1, 2, 3))
    message = find_orthogonality_violation(broken)
    assert message is not None and 'pairs' in message and 'P4' in message


def test_validator_rejects_dropped_trial_and_out_of_range_level():
    assert not is_orthogonal(PAPER_TABLE_III[:8])
    out_of_range = PAPER_TABLE_III.copy()
    out_of_range[4, 1] = 4
    assert 'outside 1-3' in find_orthogonality_violation(out_of_range)


def test_analysis_refuses_a_design_that_is_not_orthogonal():
    with pytest.raises(NotOrthogonalError, match='not orthogonal'):
        analyse_taguchi(PAPER_TABLE_III[:8], PAPER_SETTLING_TIME_S[:8])


# --- S/N (Table IV) --------------------------------------------------------------------

def test_sn_reproduces_table_iv_to_4_decimals(paper_analysis):
    np.testing.assert_allclose(paper_analysis.sn_db, PAPER_SN_DB, rtol=0, atol=0.5e-4)
    np.testing.assert_allclose(paper_analysis.sn_db, -20 * np.log10(PAPER_SETTLING_TIME_S),
                               rtol=1e-12)


def test_sn_of_repeated_runs_is_minus_10_log_mean_square():
    assert smaller_is_better_sn_db([1.0, 3.0]) == pytest.approx(-10 * math.log10(5.0), rel=1e-12)
    assert smaller_is_better_sn_db([2.0]) == pytest.approx(-20 * math.log10(2.0), rel=1e-12)


@pytest.mark.parametrize('runs', [[], [0.0], [-1.0], [math.nan], [math.inf]])
def test_sn_refuses_unusable_runs(runs):
    with pytest.raises(ValueError):
        smaller_is_better_sn_db(runs)


# --- response tables and optimum (Table V) ---------------------------------------------

def test_optimal_levels_are_table_v(paper_analysis):
    assert paper_analysis.optimal_levels == PAPER_OPTIMAL_LEVELS


def test_response_tables_match_level_means_by_hand(paper_analysis):
    sn = -20 * np.log10(PAPER_SETTLING_TIME_S)
    for factor in range(4):
        column = PAPER_TABLE_III[:, factor]
        sn_means = [sn[column == level].mean() for level in (1, 2, 3)]
        time_means = [PAPER_SETTLING_TIME_S[column == level].mean() for level in (1, 2, 3)]
        np.testing.assert_allclose(paper_analysis.sn_table.level_means[factor], sn_means,
                                   rtol=1e-12)
        np.testing.assert_allclose(paper_analysis.mean_table.level_means[factor], time_means,
                                   rtol=1e-12)
        assert paper_analysis.sn_table.delta[factor] == pytest.approx(np.ptp(sn_means), rel=1e-12)
        assert paper_analysis.mean_table.delta[factor] == pytest.approx(np.ptp(time_means),
                                                                        rel=1e-12)
    # Deltas: S/N 5.278, 0.801, 1.459, 0.300 dB; times 1.133, 0.167, 0.300, 0.133 s.
    assert paper_analysis.sn_table.rank == (1, 3, 2, 4)
    assert paper_analysis.mean_table.rank == (1, 3, 2, 4)


def test_equal_deltas_share_a_rank():
    design = PAPER_TABLE_III
    # The response depends on P1 and P2 alike, so their Deltas tie exactly.
    response = 1.0 + 0.3 * design[:, 0] + 0.3 * design[:, 1]
    analysis = analyse_taguchi(design, response)
    assert analysis.mean_table.rank[:2] == (1, 1)
    assert analysis.mean_table.rank[2:] == (3, 3)


def test_additive_prediction_at_the_optimum(paper_analysis):
    sn = -20 * np.log10(PAPER_SETTLING_TIME_S)
    sn_at_optimum = sn.mean() + sum(
        sn[PAPER_TABLE_III[:, factor] == level].mean() - sn.mean()
        for factor, level in enumerate(PAPER_OPTIMAL_LEVELS))
    time_at_optimum = PAPER_SETTLING_TIME_S.mean() + sum(
        PAPER_SETTLING_TIME_S[PAPER_TABLE_III[:, factor] == level].mean() - 2.0
        for factor, level in enumerate(PAPER_OPTIMAL_LEVELS))
    prediction = paper_analysis.prediction
    assert prediction.levels == PAPER_OPTIMAL_LEVELS
    assert prediction.sn_db == pytest.approx(sn_at_optimum, rel=1e-12)
    assert prediction.response == pytest.approx(time_at_optimum, rel=1e-12)
    # 2 - 0.6333 - 0.0667 - 0.2 - 0.0667 s = 31/30 s
    assert prediction.response == pytest.approx(31 / 30, rel=1e-12)
    assert prediction.response_from_sn == pytest.approx(10 ** (-sn_at_optimum / 20), rel=1e-12)
    assert prediction.trial_in_design is None  # (3, 3, 1, 2) is not one of the nine trials


# --- ANOVA, numeric covariates (Table VI) ------------------------------------------------

def test_numeric_anova_reproduces_table_vi(paper_analysis):
    table = paper_analysis.numeric_anova
    assert [row.source for row in table.factors] == list(PAPER_TABLE_VI)
    for row in table.factors:
        df, seq_ss, adj_ms, f_value = PAPER_TABLE_VI[row.source]
        assert row.df == df
        assert _agrees_to_printed_digits(row.seq_ss, seq_ss, 5), (row.source, row.seq_ss)
        assert _agrees_to_printed_digits(row.adj_ms, adj_ms, 5), (row.source, row.adj_ms)
        assert _agrees_to_printed_digits(row.f_value, f_value, 4), (row.source, row.f_value)
        _assert_4_significant_figures(row.f_value, f_value)
        if seq_ss >= 0.01:  # 0.00667 is printed with 3 significant figures only
            _assert_4_significant_figures(row.seq_ss, seq_ss)
    assert (table.error.df, table.total_df) == (PAPER_ERROR[0], PAPER_TOTAL[0])
    _assert_4_significant_figures(table.error.seq_ss, PAPER_ERROR[1])
    _assert_4_significant_figures(table.error.adj_ms, PAPER_ERROR[2])
    _assert_4_significant_figures(table.total_ss, PAPER_TOTAL[1])


def test_numeric_anova_equals_linear_contrasts_by_hand(paper_analysis):
    # Orthogonal design, levels 1-3 three times each: the 1-DF covariate SS is the
    # linear contrast (-1, 0, 1) of the level totals, squared over (3 * 2).
    for factor, row in enumerate(paper_analysis.numeric_anova.factors):
        column = PAPER_TABLE_III[:, factor]
        contrast = (PAPER_SETTLING_TIME_S[column == 3].sum()
                    - PAPER_SETTLING_TIME_S[column == 1].sum())
        assert row.seq_ss == pytest.approx(contrast ** 2 / 6, rel=1e-9)
        assert row.adj_ss == pytest.approx(row.seq_ss, rel=1e-9)
        assert row.f_value == pytest.approx(row.seq_ss / (0.15 / 4), rel=1e-9)
        assert row.p_value == pytest.approx(stats.f.sf(row.f_value, 1, 4), rel=1e-9)
    assert sum(row.contribution_percent for row in paper_analysis.numeric_anova.factors) + \
        paper_analysis.numeric_anova.error.contribution_percent == pytest.approx(100.0)


# --- ANOVA, categorical factors ----------------------------------------------------------

def test_categorical_anova_matches_level_means_by_hand_and_has_no_f_when_saturated(
        paper_analysis):
    table = paper_analysis.categorical_anova
    for factor, row in enumerate(table.factors):
        by_hand = _categorical_ss_by_hand(PAPER_TABLE_III[:, factor], PAPER_SETTLING_TIME_S)
        assert row.df == 2
        assert row.seq_ss == pytest.approx(by_hand, rel=1e-9)
        assert row.adj_ss == pytest.approx(by_hand, rel=1e-9)
        assert row.contribution_percent == pytest.approx(100 * by_hand / 2.26, rel=1e-9)
        assert row.f_value is None and row.p_value is None
    # 2.00667 + 0.04667 + 0.18 + 0.02667 = 2.26 s^2: the four factors take all 8 DF.
    assert [row.seq_ss for row in table.factors] == pytest.approx(
        [301 / 150, 7 / 150, 0.18, 4 / 150], rel=1e-9)
    assert table.error.df == 0 and table.error.seq_ss == 0.0 and table.error.adj_ms is None


def test_saturated_categorical_anova_pools_the_smallest_factor(paper_analysis):
    pooled = paper_analysis.categorical_anova_pooled
    assert pooled is not None and pooled.pooled_into_error == ('P4',)
    error_ss = _categorical_ss_by_hand(PAPER_TABLE_III[:, 3], PAPER_SETTLING_TIME_S)
    assert (pooled.error.df, pooled.error.seq_ss) == (2, pytest.approx(error_ss, rel=1e-9))
    assert [row.source for row in pooled.factors] == ['P1', 'P2', 'P3']
    for factor, row in enumerate(pooled.factors):
        ss = _categorical_ss_by_hand(PAPER_TABLE_III[:, factor], PAPER_SETTLING_TIME_S)
        f_value = (ss / 2) / (error_ss / 2)
        assert row.f_value == pytest.approx(f_value, rel=1e-9)
        assert row.p_value == pytest.approx(stats.f.sf(f_value, 2, 2), rel=1e-9)
    assert pooled.factors[0].f_value == pytest.approx(75.25, rel=1e-9)


def test_repeated_runs_give_pure_error_and_f_in_the_categorical_anova():
    second_run = PAPER_SETTLING_TIME_S * np.array([1.05, 0.97, 1.02, 0.99, 1.04, 0.96, 1.01,
                                                   1.03, 0.98])
    runs = np.column_stack([PAPER_SETTLING_TIME_S, second_run])
    analysis = analyse_taguchi(PAPER_TABLE_III, runs)
    np.testing.assert_allclose(analysis.sn_db, -10 * np.log10(np.mean(runs ** 2, axis=1)),
                               rtol=1e-12)
    np.testing.assert_allclose(analysis.mean_response, runs.mean(axis=1), rtol=1e-12)
    observations = runs.reshape(-1)
    table = analysis.categorical_anova
    within_trial_ss = float(np.sum((runs - runs.mean(axis=1, keepdims=True)) ** 2))
    assert table.error.df == 9 and table.total_df == 17
    assert table.error.seq_ss == pytest.approx(within_trial_ss, rel=1e-9)
    for factor, row in enumerate(table.factors):
        ss = _categorical_ss_by_hand(np.repeat(PAPER_TABLE_III[:, factor], 2), observations)
        assert row.seq_ss == pytest.approx(ss, rel=1e-9)
        assert row.f_value == pytest.approx((ss / 2) / (within_trial_ss / 9), rel=1e-9)
    assert analysis.categorical_anova_pooled is None


def test_responses_of_the_wrong_shape_or_sign_are_refused():
    with pytest.raises(ValueError, match='9 trials'):
        analyse_taguchi(PAPER_TABLE_III, PAPER_SETTLING_TIME_S[:8])
    with pytest.raises(ValueError, match='trial 3, run 1'):
        analyse_taguchi(PAPER_TABLE_III, np.where(np.arange(9) == 2, -1.0, 2.0))


# --- results as data ---------------------------------------------------------------------

def test_results_are_frozen_and_export_strict_json(paper_analysis):
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper_analysis.optimal_levels = (1, 1, 1, 1)  # type: ignore[misc]
    data = json.loads(paper_analysis.to_json())  # strict: to_json refuses NaN
    assert data['optimal_levels'] == list(PAPER_OPTIMAL_LEVELS)
    np.testing.assert_allclose(data['sn_db'], PAPER_SN_DB, atol=0.5e-4)
    assert data['numeric_anova']['factors'][0]['f_value'] == pytest.approx(51.3778, abs=5e-5)
    assert data['categorical_anova']['factors'][0]['f_value'] is None
    assert data['categorical_anova_pooled']['pooled_into_error'] == ['P4']


def test_markdown_report_carries_the_numbers(paper_analysis):
    report = format_markdown_report(paper_analysis)
    rows = {line.split('|')[1].strip(): line for line in report.splitlines()
            if line.startswith('| ')}
    trial_8 = [cell.strip() for cell in rows['8'].split('|')[1:-1]]
    assert trial_8[:5] == ['8', '3', '2', '1', '3']
    assert float(trial_8[6]) == pytest.approx(-1.58362, abs=5e-6)


def test_main_effects_plot_is_a_png(paper_analysis, tmp_path):
    from matplotlib.image import imread

    from pneu_twin.study.main_effects_plot import plot_main_effects

    path = plot_main_effects(paper_analysis, tmp_path / 'effects.png', dpi=50)
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    height, width = imread(path).shape[:2]
    assert width > height > 100  # four factor columns, two rows (response, S/N)
