"""The robust study's analysis against an independent computation (numpy, pandas,
closed-form sums of squares of an orthogonal array) on a held-out response table:
made-up settling times of 9 trials x 4 outer runs, not produced by the twin."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pneu_twin.study.l9 import l9_design
from pneu_twin.study.robust_study import analyse_outer_responses

# Held-out table [s]: rows = L9 trials, columns = outer runs; one column censored at 5 s.
HELD_OUT = np.array([
    [2.087, 2.310, 1.950, 2.640],
    [3.060, 2.980, 3.410, 5.000],
    [3.614, 3.200, 3.980, 3.550],
    [3.606, 3.700, 3.120, 4.010],
    [3.510, 2.900, 3.880, 3.330],
    [1.800, 1.760, 1.910, 1.850],
    [3.952, 4.200, 3.300, 3.770],
    [0.300, 0.400, 0.500, 4.600],
    [2.585, 2.410, 2.770, 2.500],
])


@pytest.fixture(scope='module')
def found():
    return analyse_outer_responses(l9_design(), HELD_OUT)


def _level_means(design, values):
    frame = pd.DataFrame(design, columns=['P1', 'P2', 'P3', 'P4']).assign(v=values)
    return [frame.groupby(name)['v'].mean().to_numpy() for name in ['P1', 'P2', 'P3', 'P4']]


def test_sn_mean_spread_and_response_tables(found):
    design = l9_design()
    sn = -10.0 * np.log10(np.mean(HELD_OUT ** 2, axis=1))
    np.testing.assert_allclose(found.analysis.sn_db, sn, rtol=0, atol=1e-12)
    np.testing.assert_allclose(found.analysis.mean_response, HELD_OUT.mean(axis=1), atol=1e-15)
    np.testing.assert_allclose(found.std_s, HELD_OUT.std(axis=1, ddof=1), atol=1e-15)
    for table, values in ((found.analysis.sn_table, sn),
                          (found.analysis.mean_table, HELD_OUT.mean(axis=1))):
        expected = _level_means(design, values)
        np.testing.assert_allclose(table.level_means, expected, atol=1e-12)
        np.testing.assert_allclose(table.delta, [m.max() - m.min() for m in expected], atol=1e-12)
    sn_means = _level_means(design, sn)
    assert found.optimum == tuple(int(np.argmax(m)) + 1 for m in sn_means)
    assert found.fastest == tuple(int(np.argmin(m)) + 1
                                  for m in _level_means(design, HELD_OUT.mean(axis=1)))
    # this table was made so that speed and robustness pick other sizes for P1:
    # trial 8 (P1 = 3) is fast on average but spreads over 0.3-4.6 s
    assert found.optimum != found.fastest


def test_anova_of_sn_matches_closed_form_sums_of_squares(found):
    design = l9_design()
    sn = np.asarray(found.analysis.sn_db)
    grand = sn.mean()
    categorical = found.sn_anova['categorical']
    for column, row in enumerate(categorical.factors):
        level_means = np.array([sn[design[:, column] == lv].mean() for lv in (1, 2, 3)])
        assert row.seq_ss == pytest.approx(3 * np.sum((level_means - grand) ** 2), rel=1e-9)
        assert row.df == 2
    assert categorical.error.df == 0   # saturated: one S/N per trial
    numeric = found.sn_anova['numeric']
    for column, row in enumerate(numeric.factors):
        contrast = np.sum((design[:, column] - 2) * sn)
        assert row.seq_ss == pytest.approx(contrast ** 2 / 6.0, rel=1e-9)   # linear, 1 DF
    pooled = found.sn_anova['categorical_pooled']
    smallest = min(categorical.factors, key=lambda r: r.seq_ss)
    assert pooled.pooled_into_error == (smallest.source,)
    assert pooled.error.seq_ss == pytest.approx(smallest.seq_ss, rel=1e-9)
    for row in pooled.factors:
        f = (row.seq_ss / 2) / (smallest.seq_ss / 2)
        assert row.f_value == pytest.approx(f, rel=1e-9)
        assert row.p_value == pytest.approx(stats.f.sf(f, 2, 2), rel=1e-9)


def test_anova_of_the_mean_counts_every_outer_run(found):
    design = l9_design()
    y = HELD_OUT
    grand = y.mean()
    table = found.analysis.categorical_anova
    factor_ss = []
    for column, row in enumerate(table.factors):
        level_means = np.array([y[design[:, column] == lv].mean() for lv in (1, 2, 3)])
        factor_ss.append(12 * np.sum((level_means - grand) ** 2))   # 3 trials x 4 runs per level
        assert row.seq_ss == pytest.approx(factor_ss[-1], rel=1e-9)
    total_ss = np.sum((y - grand) ** 2)
    error_ss = total_ss - sum(factor_ss)
    assert table.error.df == 36 - 1 - 8
    assert table.error.seq_ss == pytest.approx(error_ss, rel=1e-9)
    for row, ss in zip(table.factors, factor_ss):
        assert row.f_value == pytest.approx((ss / 2) / (error_ss / 27), rel=1e-9)
