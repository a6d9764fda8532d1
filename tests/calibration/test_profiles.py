"""Stopping profiles (:mod:`pneu_twin.calibration.profiles`): each side walks out from
the answer over the full grid's points and ends at its first point above the
threshold; the fit's answer, intervals and flags are the full grid's, with fewer runs.

Runs in the smooth regime of test_calibration (break-away 20 N) on 1.5 s steps."""
from __future__ import annotations

import numpy as np
import pytest

from pneu_twin.calibration import FitOptions, calibrate, resolve_free
from pneu_twin.calibration.fit_result import ParameterEstimate
from pneu_twin.calibration.profiles import (profile_bracket, profile_interval, profile_threshold,
                                            profiles_around)
from pneu_twin.calibration.residuals import Evaluator, jacobian_points, simulate_points
from pneu_twin.calibration.sim_pool import simulation_pool
from tests.calibration.smooth_regime import smooth_params, twin_table

FREE = ['friction.coulomb_n', 'control.gain_v_per_m']
STEP = 0.05
GRID = np.linspace(0.0, 1.0, 5)


@pytest.mark.parametrize('ssr, threshold, interval, bracket', [
    ([5, 2, 1, 3, 6], 2.5, (0.25, 0.5), (0.0, 0.75)),      # the ends lie in [0, .25], [.5, .75]
    ([5, 3, 1, 3, 6], 2.0, (0.5, 0.5), (0.25, 0.75)),      # the answer alone: the grid's step
    ([1, 2, 5, 6, 7], 2.5, (0.0, 0.25), (0.0, 0.5)),       # reaching the bound: the bound
    ([5, 5, 5, 5, 5], 2.0, (np.nan, np.nan), (np.nan, np.nan))])
def test_the_interval_and_the_grid_values_next_outside_it(ssr, threshold, interval, bracket):
    ssr = np.array(ssr, dtype=float)
    np.testing.assert_equal(profile_interval(GRID, ssr, threshold), interval)
    np.testing.assert_equal(profile_bracket(GRID, ssr, threshold), bracket)


def test_an_interval_of_the_answer_alone_is_said_to_be_narrower_than_its_grid():
    def estimate(interval, bracket):
        return ParameterEstimate('friction.coulomb_n', 'N', 40.0, 46.82, 0.0, 300.0, 1.2,
                                 interval, True, profile_bracket=bracket)
    alone = estimate((46.82, 46.82), (37.5, 75.0)).describe()
    assert 'profile narrower than its grid' in alone and '[37.5, 75]' in alone
    assert 'profile [46.82, 46.82]' not in alone
    wide = estimate((37.5, 75.0), (0.0, 112.5)).describe()
    assert 'profile [37.5, 75] (its ends inside [0, 112.5])' in wide


@pytest.fixture(scope='module')
def smooth_base():
    return smooth_params()


@pytest.fixture(scope='module')
def free(smooth_base):
    return resolve_free(FREE, smooth_base, {'control.gain_v_per_m': (5.0, 40.0)})


@pytest.fixture(scope='module')
def table(smooth_base, free):
    """The twin's own settling times at coulomb 45 N, gain 28 V/m, printed to 0.1 s as
    Table IV prints them."""
    return twin_table(smooth_base, free, [45.0, 28.0], digits=1)


def expected_walk(full_grid, full_ssr, extra, centre, threshold):
    """The points a walk takes, from the full grid's numbers: outward on each side,
    nearest first, up to and including the first above the threshold."""
    known = dict(zip(full_grid.tolist(), full_ssr.tolist())) | extra
    line = sorted(known)
    taken = {centre: known[centre]}
    for side in ([v for v in line if v < centre][::-1], [v for v in line if v > centre]):
        for value in side:
            taken[value] = known[value]
            if known[value] > threshold:
                break
    return sorted(taken), [taken[v] for v in sorted(taken)]


def test_a_walk_takes_the_full_grids_points_up_to_the_first_above_the_threshold(
        smooth_base, free, table):
    """Around a centre off the answer (so that the walks are several points long: the
    coulomb side to the left runs to its bound, the gain side upward to its bound)."""
    centre = np.array([0.1, 0.6])
    full_eval, walk_eval = Evaluator(table, smooth_base, free), Evaluator(table, smooth_base, free)
    full = profiles_around(full_eval, centre, 9, STEP)
    with simulation_pool(2, warm_up=smooth_base):
        walked = profiles_around(walk_eval, centre, 9, STEP, stop=True)
    threshold = profile_threshold(full_eval(centre), len(free))
    jacobian = jacobian_points(centre, STEP)[0]
    lengths = []
    for j, ((grid, ssr), (w_grid, w_ssr)) in enumerate(zip(full, walked)):
        # the Jacobian's point on this line is simulated anyway: a point of the walk
        point = float(jacobian[j][j])
        extra = {point: float(full_eval(jacobian[j]) @ full_eval(jacobian[j]))}
        grid_e, ssr_e = expected_walk(grid, ssr, extra, float(centre[j]), threshold)
        assert w_grid.tolist() == grid_e and w_ssr.tolist() == ssr_e     # the same numbers
        lengths.append(len(w_grid))
    # coulomb: 0 to 0.375 (the centre 0.1, the Jacobian's 0.15); gain 0.5 to 1 (0.6, 0.65)
    assert lengths == [6, 7], lengths
    # each point once: the walks' points, the centre shared by both (not cached here)
    assert walk_eval.simulations == (sum(lengths) - 1) * len(table.items)
    assert full_eval.simulations > walk_eval.simulations


def test_the_fit_with_stopping_profiles_is_the_full_grids_fit_with_fewer_runs(
        smooth_base, free, table):
    budget = dict(starts=6, refine=2, max_nfev=15, profile_points=9, jacobian_reuse=0.5,
                  refine_within=1.5)
    full = calibrate(table, smooth_base, free, FitOptions(**budget), jobs=2)
    stop = calibrate(table, smooth_base, free, FitOptions(**budget, profile_stop=True), jobs=2)
    full_d, stop_d = full.to_dict(), stop.to_dict()
    brackets = [(p.pop('profile_bracket'), q.pop('profile_bracket'))
                for p, q in zip(full_d['parameters'], stop_d['parameters'])]
    for key in ('rms', 'parameters', 'undetermined', 'items', 'residual_variance',
                'jtj_condition', 'starts'):
        assert stop_d[key] == full_d[key], key          # to the bit, intervals included
    # the grid values next outside the interval: the walk's grid also holds the Jacobian's
    # point on the line, so its bracket is the full grid's or tighter, never wider
    for (f_lo, f_hi), (s_lo, s_hi) in brackets:
        assert f_lo <= s_lo and s_hi <= f_hi, (f_lo, f_hi, s_lo, s_hi)
    assert stop.simulations < full.simulations
    for p, q in zip(full.profiles, stop.profiles):
        at = dict(zip(p.values, p.rms))
        assert sum(v in at for v in q.values) >= len(q.values) - 1   # the Jacobian's point
        assert all(at[v] == r for v, r in zip(q.values, q.rms) if v in at)
    # the per-item figures of the runs started ahead are those of the answer's runs
    values = [p.value for p in stop.parameters]
    runs = simulate_points(table, smooth_base, free, [values])[0]
    assert [i.figures for i in stop.items] == \
        [item.observation.summary(run) for item, run in zip(table.items, runs)]
    assert [s.name for s in stop.stages] == ['starts', 'local', 'profiles', 'summary']
    assert sum(s.simulations for s in stop.stages) == stop.simulations
