"""The calibration's economies: the simulation pool (same bits), Jacobian reuse and
refine_within (fewer simulations, the same fit).

Runs in the smooth regime of test_calibration (break-away 20 N) on 1.5 s steps, so
each fit takes seconds."""
from __future__ import annotations

import multiprocessing

import numpy as np
import pytest

from pneu_twin.calibration import FitOptions, calibrate, resolve_free
from pneu_twin.calibration.engine_jobs import _Jacobian
from pneu_twin.calibration.residuals import Evaluator, point_residuals, simulate_points
from pneu_twin.calibration.sim_pool import pool_is_open, simulation_pool
from tests.calibration.smooth_regime import LEVELS, smooth_params, twin_table

@pytest.fixture(scope='module')
def smooth_base():
    return smooth_params()


@pytest.fixture(scope='module')
def table(smooth_base):
    """Settling times the twin itself gives at coulomb 45 N, gain 28 V/m, rounded to
    10 ms as a table would print them."""
    free = resolve_free(['friction.coulomb_n', 'control.gain_v_per_m'], smooth_base)
    return twin_table(smooth_base, free, [45.0, 28.0], digits=2)


def test_pool_splits_batches_without_changing_a_bit(smooth_base, table):
    free = resolve_free(['friction.coulomb_n', 'control.gain_v_per_m'], smooth_base)
    points = [[30.0, 20.0], [45.0, 28.0], [60.0, 35.0]]
    alone = simulate_points(table, smooth_base, free, points)
    with simulation_pool(2, warm_up=smooth_base) as jobs:
        assert jobs == 2 and pool_is_open()
        pooled = simulate_points(table, smooth_base, free, points)
        pooled_r = point_residuals(table, smooth_base, free, points)   # taken in the workers
        # the batch really ran in forked children (15 sets over 2 processes)
        assert len(multiprocessing.active_children()) >= 1
    assert not pool_is_open()
    alone_r = point_residuals(table, smooth_base, free, points)
    assert len(alone_r) == 3 and all(len(r) == len(LEVELS) for r in alone_r)
    assert all(np.array_equal(a, b) for a, b in zip(alone_r, pooled_r))
    for row_alone, row_pooled in zip(alone, pooled):
        for a, b in zip(row_alone, row_pooled):
            assert a.params == b.params
            assert np.array_equal(a.states, b.states) and np.array_equal(a.commands_v, b.commands_v)
            assert np.array_equal(a.mass_in_kg, b.mass_in_kg) and np.array_equal(a.friction_work_j, b.friction_work_j)
    with pytest.raises(ValueError, match='jobs = 0'):
        with simulation_pool(0):
            pass


def test_jacobian_kept_only_while_the_point_stays_in_its_window(smooth_base, table):
    free = resolve_free(['friction.coulomb_n', 'control.gain_v_per_m'], smooth_base)
    evaluate = Evaluator(table, smooth_base, free)
    jac = _Jacobian(evaluate, step=0.05, reuse=0.5)
    u = np.array([0.2, 0.4])
    first = jac(u)
    taken = evaluate.simulations
    # moved 0.02 < 0.5 * 0.05 in every coordinate: the same Jacobian, no simulation
    assert np.array_equal(jac(u + [0.02, -0.02]), first) and evaluate.simulations == taken
    # moved 0.03 >= 0.025 in one coordinate: a new one (3 new points of 5 items)
    again = jac(u + [0.03, 0.0])
    assert evaluate.simulations == taken + 3 * len(table.items)
    assert not np.array_equal(again, first)
    never = _Jacobian(evaluate, step=0.05, reuse=0.0)
    never(u)
    assert np.array_equal(never(u), first)      # cached points: same numbers


def test_economies_give_the_same_fit_with_fewer_simulations(smooth_base, table):
    """Old settings against jacobian_reuse + refine_within + 2 jobs: the same best point
    within the table's print resolution (10 ms), with fewer simulations."""
    free = resolve_free(['friction.coulomb_n', 'control.gain_v_per_m'], smooth_base,
                        {'control.gain_v_per_m': (5.0, 40.0)})
    budget = dict(starts=6, refine=2, max_nfev=15, profile_points=5)
    old = calibrate(table, smooth_base, free, FitOptions(**budget))
    new = calibrate(table, smooth_base, free,
                    FitOptions(**budget, jacobian_reuse=0.5, refine_within=1.5), jobs=2)
    assert new.simulations < old.simulations, (new.simulations, old.simulations)
    for fit in (old, new):      # every simulation is in one stage, in the order they ran
        assert [s.name for s in fit.stages] == ['starts', 'local', 'profiles', 'summary']
        assert sum(s.simulations for s in fit.stages) == fit.simulations
        assert fit.stages[0].simulations == 6 * len(table.items)
        assert 0.0 < sum(s.wall_time_s for s in fit.stages) <= fit.wall_time_s
    # the rounding of a 10 ms table alone is an RMS error of 0.01/sqrt(12) = 2.9 ms
    assert abs(new.rms - old.rms) <= 0.1 * 0.01 / np.sqrt(12.0), (new.rms, old.rms)
    for p, q in zip(old.parameters, new.parameters):
        assert q.std_error is not None and p.std_error is not None
        assert abs(q.value - p.value) <= 0.5 * p.std_error, (p, q)
    assert len(new.starts) <= len(old.starts)


def test_min_trial_step_ends_a_local_fit_at_its_last_accepted_point(smooth_base, table):
    """A trial under the resolution is not simulated: the fit ends where it stood, on
    the path of the full fit, with fewer runs (off by default: on this smooth table it
    also ends fits that small steps were still improving)."""
    from pneu_twin.calibration.engine_jobs import local_fit
    free = resolve_free(['friction.coulomb_n', 'control.gain_v_per_m'], smooth_base,
                        {'control.gain_v_per_m': (5.0, 40.0)})
    start = [0.1, 0.7]
    full = local_fit(table, smooth_base, free, start, 0.05, 15, [], 0.5)
    cut = local_fit(table, smooth_base, free, start, 0.05, 15, [], 0.5, min_trial_step=0.1)
    assert cut['simulations'] < full['simulations'], (cut['simulations'], full['simulations'])
    # every point it simulated is a point of the full fit's path, in the same order
    full_path = [u for u, _ in full['evaluated']]
    assert [u for u, _ in cut['evaluated']] == full_path[:len(cut['evaluated'])]
    # it ends at an evaluated point (the last accepted), reported with its own RMS
    ends = {tuple(round(x, 12) for x in u) for u, _ in cut['evaluated']}
    units = tuple(round(p.to_unit(v), 12) for p, v in zip(free, cut['end']))
    assert units in ends
    r_end = dict((tuple(round(x, 12) for x in u), r) for u, r in cut['evaluated'])[units]
    assert cut['end_rms'] == pytest.approx(float(np.sqrt(np.mean(np.square(r_end)))), rel=1e-12)
    with pytest.raises(ValueError, match=r'min_trial_step = 1 is outside \[0, 1\)'):
        FitOptions(min_trial_step=1)


def test_refine_within_one_refines_only_the_best_start(smooth_base, table):
    free = resolve_free(['control.gain_v_per_m'], smooth_base)
    result = calibrate(table, smooth_base, free,
                       FitOptions(starts=4, refine=3, max_nfev=4, profile_points=0,
                                  refine_within=1.0))
    assert len(result.starts) == 1
    with pytest.raises(ValueError, match='refine_within = 0.5 must be >= 1'):
        FitOptions(refine_within=0.5)
    with pytest.raises(ValueError, match=r'jacobian_reuse = 2 is outside \[0, 1\]'):
        FitOptions(jacobian_reuse=2)


@pytest.mark.parametrize('flag, value, needle', [
    ('--jobs', '0', '--jobs 0 is outside the allowed range: >= 1'),
    ('--jacobian-reuse', '1.5', '--jacobian-reuse 1.5 is outside the allowed range [0, 1]'),
    ('--refine-within', 'nan', '--refine-within nan is outside the allowed range: >= 1'),
    ('--min-trial-step', '1', '--min-trial-step 1.0 is outside the allowed range [0, 1)'),
])
def test_bad_economy_flags_are_refused_before_any_run(tmp_path, flag, value, needle):
    """In-process (the subprocess path of a UsageError, one line and exit 2, is what
    test_calibration's bad-input cases check)."""
    import argparse

    from pneu_twin.commands import calibrate as command
    from pneu_twin.commands.usage import UsageError
    parser = argparse.ArgumentParser()
    command.add_arguments(parser)
    args = parser.parse_args(['--reference', str(tmp_path / 'absent.csv'), flag, value])
    with pytest.raises(UsageError) as refused:
        command.run(args)
    assert str(refused.value) == needle
