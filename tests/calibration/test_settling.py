"""The calibration's cheaper paths give the numbers of the paths they replace, to the bit:
the settling time of X alone (:mod:`pneu_twin.calibration.settling`) against the whole
run analysis, and the Jacobian simulated ahead in the profiles' batch against one
simulated when asked."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from pneu_twin.calibration import apply_values, resolve_free, table_reference
from pneu_twin.calibration.residuals import Evaluator, jacobian_points
from pneu_twin.calibration.settling import (BASELINE_ENV, analysis_path, analysis_path_on,
                                            total_settling_time_s)
from pneu_twin.model.closed_loop import StepScenario, settling_time_s, simulate_batch
from pneu_twin.model.params import load_params
from pneu_twin.study.sizes import sized_params

LEVELS = [(1, 1, 1, 1), (2, 2, 3, 1), (3, 3, 2, 1), (3, 2, 1, 3), (2, 3, 1, 2)]


@pytest.fixture(scope='module')
def varied_runs():
    """5 s and 1.5 s steps of the paper preset at sizes, gains and frictions that settle
    early, settle late (stick-slip), overshoot, or never settle within the run."""
    paper = load_params('paper')
    free = resolve_free(['friction.breakaway_n', 'control.gain_v_per_m'], paper)
    sets = [sized_params(apply_values(paper, free, values), levels)
            for values in ([46.82, 10.0], [5.0, 40.0], [300.0, 10.0], [46.82, 2000.0],
                           [0.0, 1.0])
            for levels in LEVELS[:3]]
    return (simulate_batch(sets, StepScenario(setpoint_m=0.1, duration_s=5.0))
            + simulate_batch(sets, StepScenario(setpoint_m=0.1, duration_s=1.5)))


@pytest.mark.parametrize('band', [0.02, 0.05, 0.005])
def test_total_settling_time_is_the_run_analysis(varied_runs, band):
    full = [settling_time_s(r, band) for r in varied_runs]
    alone = [total_settling_time_s(r, band) for r in varied_runs]
    assert alone == full        # every float to the bit, every None where it is None
    # the cases the equality must cover are all there
    assert any(t is None for t in full) and sum(t is not None for t in full) >= 5
    assert len({t for t in full if t is not None}) >= 5


def test_other_steps_go_through_the_run_analysis(monkeypatch):
    """A step after t = 0, a step of nothing, and the baseline switch: the full analysis."""
    params = load_params('paper')
    late, none = simulate_batch([params], StepScenario(setpoint_m=0.1, duration_s=2.0,
                                                       t_step_s=0.3))[0], \
        simulate_batch([params], StepScenario(setpoint_m=0.0, duration_s=0.5))[0]
    for run in (late, none):
        assert total_settling_time_s(run, 0.02) == settling_time_s(run, 0.02)
    assert total_settling_time_s(none, 0.02) is None
    calls = []
    monkeypatch.setattr('pneu_twin.calibration.settling.settling_time_s',
                        lambda result, band: calls.append(band) or 1.0)
    step = simulate_batch([params], StepScenario(setpoint_m=0.1, duration_s=0.5))[0]
    total_settling_time_s(step, 0.02)
    assert calls == []
    with analysis_path():
        assert total_settling_time_s(step, 0.02) == 1.0 and calls == [0.02]
    assert not analysis_path_on()
    total_settling_time_s(step, 0.02)
    assert calls == [0.02]


def test_the_baseline_switch_is_read_from_the_environment_once_at_import():
    probe = ('import os; from pneu_twin.calibration import settling as s; a = s.analysis_path_on(); '
             f'os.environ.pop({BASELINE_ENV!r}); print(a, s.analysis_path_on())')
    for value, expected in (('analysis', 'True True'), ('other', 'False False')):
        out = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                             env={**os.environ, BASELINE_ENV: value}, check=True, timeout=120)
        assert out.stdout.split() == expected.split()


def test_jacobian_simulated_ahead_is_the_one_simulated_when_asked():
    paper = load_params('paper')
    free = resolve_free(['friction.coulomb_n', 'control.gain_v_per_m'], paper)
    short = StepScenario(setpoint_m=0.1, duration_s=1.0)
    table = table_reference(LEVELS, [0.8] * len(LEVELS), scenario=short, name='synthetic')
    centre = np.array([0.3, 0.4])
    batch = [centre, centre + [0.2, 0.0], centre + [0.0, -0.2]]
    asked, ahead = Evaluator(table, paper, free), Evaluator(table, paper, free)
    asked.many(batch)
    jac_asked = asked.jacobian(centre, 0.05)
    ahead.many(batch, ahead=jacobian_points(centre, 0.05)[0])
    # simulated (and counted) with the batch, but not yet part of the fit's record
    assert ahead.simulations == asked.simulations == 5 * len(LEVELS)
    assert len(ahead.evaluated) == 3 and ahead.batches == 1
    jac_ahead = ahead.jacobian(centre, 0.05)
    assert ahead.simulations == asked.simulations and ahead.batches == 1
    assert np.array_equal(jac_ahead, jac_asked) and jac_asked.shape == (len(LEVELS), 2)
    assert [(u.tolist(), r.tolist()) for u, r in ahead.evaluated] == \
        [(u.tolist(), r.tolist()) for u, r in asked.evaluated]
    assert np.array_equal(ahead.best_u, asked.best_u) and ahead.best_cost == asked.best_cost
