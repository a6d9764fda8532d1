"""Calibration (pneu_twin.calibration, `pneu calibrate`): recovery, one code path, bad input.

Recovery runs in the twin's friction-dominated but smooth regime (break-away 20 N):
there the step responses change smoothly with the parameters.  With the paper's
200 N break-away the response is a stick-slip staircase whose trajectory cost has a
basin only a few N wide (see the calibration study); recovery there depends on a
start landing in it, which a fast test cannot afford to search for.
"""
from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pneu_control.contract import (SETPOINT_A_TOPIC, SETPOINT_B_TOPIC, SETPOINT_TOPIC,
                                   STATE_A_TOPIC, STATE_B_TOPIC)
from pneu_twin.bag import BagWriter, cdr
from pneu_twin.calibration import (CalibrationError, FitOptions, Reference, allowed_names,
                                   apply_values, bag_reference, calibrate, preset_yaml,
                                   resolve_free, runs_reference, table_reference)
from pneu_twin.calibration import sim_pool as sim_pool_module
from pneu_twin.calibration.residuals import Evaluator
from pneu_twin.model.closed_loop import (SimulationResult, StepScenario, settling_time_s, simulate,
                                         simulate_batch)
from pneu_twin.model.params import load_params
from pneu_twin.study.sizes import sized_params

SHORT = StepScenario(setpoint_m=0.1, duration_s=1.5)
NOISE_M = 2e-4          # transducer noise of the synthetic bag [m]
NOISE_S = 0.005         # noise on the synthetic settling times [s]
TRUTH = {'friction.coulomb_n': 45.0, 'control.gain_v_per_m': 60.0}


@pytest.fixture(scope='module')
def smooth_base():
    """The paper preset with a 20 N break-away (no stick-slip staircase)."""
    paper = load_params('paper')
    breakaway = resolve_free(['friction.breakaway_n'], paper)
    return apply_values(paper, breakaway, [20.0])


def write_bag(path: Path, result: SimulationResult, noise_m: float, seed: int = 0) -> None:
    """The simulated run as the recorder would write it, with transducer noise."""
    rng = np.random.default_rng(seed)
    stamps = np.round(result.t_s * 1e9).astype(np.int64)
    ratio = result.params.control.split_ratio_a
    with BagWriter(path) as writer:
        for topic in (SETPOINT_TOPIC, SETPOINT_A_TOPIC, SETPOINT_B_TOPIC, STATE_A_TOPIC,
                      STATE_B_TOPIC):
            writer.add_topic(topic)
        encoded = {}
        for topic, axis in ((STATE_A_TOPIC, result.axis('a')), (STATE_B_TOPIC, result.axis('b'))):
            encoded[topic] = cdr.encode_columns(cdr.CYLINDER_STATE, {
                'stamp_ns': stamps,
                'position': axis.position_m + rng.normal(0.0, noise_m, len(stamps)),
                'velocity': axis.velocity_m_s, 'pressure_cap': axis.pressure_cap_pa,
                'pressure_rod': axis.pressure_rod_pa})
        x = result.scenario.setpoint_m
        for topic, value in ((SETPOINT_TOPIC, x), (SETPOINT_A_TOPIC, ratio * x),
                             (SETPOINT_B_TOPIC, (1 - ratio) * x)):
            writer.write(topic, cdr.encode_message(cdr.SETPOINT, {
                'header.stamp.sec': 0, 'header.stamp.nanosec': 0, 'position': value}), 0)
        for i, stamp in enumerate(stamps.tolist()):
            writer.write(STATE_A_TOPIC, encoded[STATE_A_TOPIC][i], stamp)
            writer.write(STATE_B_TOPIC, encoded[STATE_B_TOPIC][i], stamp)


def within_uncertainty(estimate, truth: float, tolerance: float) -> bool:
    """Within 3 standard errors, or the tolerance when the error is smaller than it."""
    allowed = max(3.0 * (estimate.std_error or 0.0), tolerance)
    return abs(estimate.value - truth) <= allowed


def test_recovery_from_a_bag(tmp_path, smooth_base):
    free = resolve_free(list(TRUTH), smooth_base)
    truth = apply_values(smooth_base, free, list(TRUTH.values()))
    bag = tmp_path / 'step.mcap'
    write_bag(bag, simulate(truth, SHORT), NOISE_M)
    reference = bag_reference([bag])            # through the real reader
    result = calibrate(reference, smooth_base, free,
                       FitOptions(starts=6, refine=1, max_nfev=15, profile_points=5))
    # the fit explains the data down to the noise: RMS ~ NOISE_M
    assert result.rms < 1.5 * NOISE_M, result.to_json()
    assert result.start_rms > 10 * NOISE_M
    coulomb, gain = result.parameters
    # tolerances: 3 standard errors, at least 5 N / 3 % (the FD Jacobian is taken
    # with a 1 % step of the log-scaled gain range, 9 % in gain)
    assert within_uncertainty(coulomb, TRUTH['friction.coulomb_n'], 5.0), coulomb
    assert within_uncertainty(gain, TRUTH['control.gain_v_per_m'], 0.03 * 60.0), gain
    assert coulomb.std_error is not None and gain.std_error is not None
    assert result.undetermined == []
    assert result.residual_variance == pytest.approx(NOISE_M ** 2, rel=0.5)


def test_recovery_from_a_table(smooth_base):
    """Settling times of four size combinations, made by the twin at gain 28 V/m.

    The bounds keep the gain on the branch where settling time falls with gain (up to
    ~40 V/m in this regime); above ~80 V/m it rises again with overshoot, so a table
    of settling times alone has two answers (the profile shows both) - a property of
    the data, not of the fit."""
    gain_true = 28.0
    free = resolve_free(['control.gain_v_per_m'], smooth_base,
                        {'control.gain_v_per_m': (5.0, 40.0)})
    truth = apply_values(smooth_base, free, [gain_true])
    levels = [(1, 1, 1, 1), (2, 2, 3, 1), (3, 3, 2, 1), (3, 2, 1, 3)]
    results = simulate_batch([sized_params(truth, lv) for lv in levels], SHORT)
    times = [settling_time_s(r) for r in results]
    assert all(t is not None for t in times)
    rng = np.random.default_rng(3)
    observed = [t + rng.normal(0.0, NOISE_S) for t in times]
    reference = table_reference(levels, observed, scenario=SHORT, name='synthetic')
    result = calibrate(reference, smooth_base, free,
                       FitOptions(starts=6, refine=1, max_nfev=15, profile_points=9))
    (gain,) = result.parameters
    # settling time moves ~2.5 % per 1 % of gain here, so NOISE_S (~1 % of 0.6 s)
    # allows well under 1 % of gain: 3 standard errors or 3 %
    assert within_uncertainty(gain, gain_true, 0.03 * gain_true), result.to_json()
    assert result.rms < 3 * NOISE_S
    assert result.start_rms > 0.3       # gain 10 V/m: far too slow
    assert len(result.items) == 4 and all(len(i.residuals) == 1 for i in result.items)
    assert gain.determined


def test_table_and_bag_share_one_residual_path(monkeypatch, smooth_base):
    """Both kinds evaluate through simulate_points: one simulate_batch call per scenario
    for a whole batch of points, whatever the reference kind (without a pool, the batch
    runs in sim_pool's fallback)."""
    calls = []
    real = sim_pool_module.simulate_batch

    def counting(sets, scenario):
        calls.append((len(sets), scenario))
        return real(sets, scenario)

    monkeypatch.setattr(sim_pool_module, 'simulate_batch', counting)
    free = resolve_free(['control.gain_v_per_m'], smooth_base)
    table = table_reference([(1, 1, 1, 1), (3, 3, 1, 2)], [0.5, 0.6], scenario=SHORT)
    steps = runs_reference([simulate(smooth_base, SHORT).run()], ['sim'])
    for reference, n_items in ((table, 2), (steps, 1)):
        calls.clear()
        Evaluator(reference, smooth_base, free).many([[0.2], [0.3], [0.4]])
        assert calls == [(3 * n_items, SHORT)]
    # the bag-like reference of the twin's own run has zero residual at the start
    assert np.allclose(Evaluator(steps, smooth_base, free)([free[0].to_unit(10.0)]), 0.0)


def test_not_settled_counts_as_the_duration(smooth_base):
    """A response that does not settle gives a finite residual: duration - observed."""
    slow = replace(smooth_base, control=replace(smooth_base.control, gain_v_per_m=1.0))
    reference = table_reference([(1, 1, 1, 1)], [0.5], scenario=SHORT)
    free = resolve_free(['control.gain_v_per_m'], slow)
    (residual,) = Evaluator(reference, slow, free)([0.0])
    assert settling_time_s(simulate(sized_params(slow, (1, 1, 1, 1)), SHORT)) is None
    assert residual == pytest.approx(SHORT.duration_s - 0.5)


def test_shared_and_per_cylinder_names(smooth_base):
    free = resolve_free(['friction.coulomb_n', 'cylinder_b.valve.sonic_conductance_m3_s_pa'],
                        smooth_base)
    out = apply_values(smooth_base, free, [55.0, 2e-8])
    assert out.cylinder_a.friction.coulomb_n == out.cylinder_b.friction.coulomb_n == 55.0
    assert out.cylinder_b.valve.sonic_conductance_m3_s_pa == 2e-8
    assert out.cylinder_a.valve.sonic_conductance_m3_s_pa == 1.462e-8
    for p in free:
        assert p.from_unit(p.to_unit(p.start)) == pytest.approx(p.start)
    with pytest.raises(CalibrationError, match='both set cylinder_a.friction.coulomb_n'):
        resolve_free(['friction.coulomb_n', 'cylinder_a.friction.coulomb_n'], smooth_base)
    with pytest.raises(CalibrationError, match='mixes residual units'):
        Reference('mixed', 'table', table_reference([(1, 1, 1, 1)], [0.5]).items
                  + runs_reference([simulate(smooth_base, SHORT).run()]).items)
    assert 'control.gain_v_per_m' in allowed_names()


def test_fitted_preset_loads_back(tmp_path, smooth_base):
    free = resolve_free(['control.gain_v_per_m'], smooth_base)
    reference = table_reference([(3, 3, 1, 2)], [0.4], scenario=SHORT)
    result = calibrate(reference, smooth_base, free,
                       FitOptions(starts=3, refine=0, profile_points=3))
    text = preset_yaml(result)
    assert text.startswith('# Calibrated by `pneu calibrate`')
    assert 'RMS error' in text and 'control.gain_v_per_m' in text
    path = tmp_path / 'fitted.yaml'
    path.write_text(text)
    loaded = load_params(path)
    assert loaded == result.fitted_params
    assert loaded.control.gain_v_per_m == pytest.approx(result.parameters[0].value)
    assert loaded.cylinder_a.friction.breakaway_n == 20.0


L9 = ['1,1,1,1', '1,2,2,2', '1,3,3,3', '2,1,2,3', '2,2,3,1', '2,3,1,2', '3,1,3,2', '3,2,1,3',
      '3,3,2,1']


def l9_rows(times: list[float]) -> list[str]:
    return [f'{i},{levels},{t}' for i, (levels, t) in enumerate(zip(L9, times), start=1)]


# --- the command, in a subprocess -------------------------------------------------

def pneu(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'pneu_twin.cli', 'calibrate', *args],
                          capture_output=True, text=True, env=os.environ.copy(), timeout=120)


def table_csv(path: Path, rows: list[str], header: str = 'trial,P1,P2,P3,P4,settling_time_s'):
    path.write_text('\n'.join([header, *rows]) + '\n')
    return str(path)


@pytest.fixture
def good_csv(tmp_path):
    """A CSV reference is a Taguchi table: read_taguchi_csv wants the full L9 design."""
    return table_csv(tmp_path / 'good.csv', l9_rows([0.4] * 9))


@pytest.mark.parametrize('case, extra, needle', [
    ('unknown name', ['--free', 'friction.grip_n'], "unknown free parameter 'friction.grip_n' "
                                                     '(allowed: friction.viscous_n_s_m'),
    ('bounds exclude start', ['--free', 'friction.coulomb_n', '--bounds',
                              'friction.coulomb_n=50:100'],
     f"exclude its start value {load_params('paper').cylinder_a.friction.coulomb_n:g}"),
    ('malformed bounds', ['--free', 'friction.coulomb_n', '--bounds', 'friction.coulomb_n=5'],
     'must read NAME=LO:HI'),
    # refused before the search, not when the search first reaches the impossible end
    ('bounds beyond the physical range', ['--free', 'friction.coulomb_n', '--bounds',
                                          'friction.coulomb_n=-5:100'],
     'the low end -5 N is not a physical parameter: cylinder_a.friction.coulomb_n = -5.0 is '
     'outside the allowed range'),
])
def test_bad_parameters_exit_2_with_one_line(good_csv, case, extra, needle):
    done = pneu('--reference', good_csv, *extra)
    assert done.returncode == 2, (case, done.stderr)
    assert done.stderr.count('\n') == 1 and done.stderr.startswith('pneu calibrate: error: ')
    assert needle in done.stderr
    assert done.stdout == ''


@pytest.mark.parametrize('case, rows, header, needle', [
    ('level outside 1-3', ['1,1,1,1,4,2.4'], None, "level '4' is outside 1-3"),
    ('wrong columns', ['1,1,1,1,2.4'], 'trial,P1,P2,P3,settling_time_s',
     'missing level column P4'),
    ('no response column', ['1,1,1,1,1,2.4'], 'trial,P1,P2,P3,P4,rise_time_s',
     "missing response column 'settling_time_s'"),
    ('time a 5 s run cannot show', l9_rows([2.0] * 8 + [4.5]), None, 'outside (0, 4] s'),
    ('not the L9 design', ['1,1,1,1,1,2.4'], None, 'the design is not orthogonal'),
])
def test_references_off_the_design_exit_2(tmp_path, case, rows, header, needle):
    path = table_csv(tmp_path / 'bad.csv', rows,
                     *(() if header is None else (header,)))
    done = pneu('--reference', path)
    assert done.returncode == 2, (case, done.stderr)
    assert done.stderr.count('\n') == 1 and needle in done.stderr, done.stderr


def test_command_fits_and_writes_a_loadable_preset(tmp_path, good_csv):
    out = tmp_path / 'fitted.yaml'
    done = pneu('--reference', good_csv, '--free', 'control.gain_v_per_m', '--duration', '1.5',
                '--starts', '3', '--refine', '0', '--profile-points', '3', '--json',
                '--out', str(out))
    assert done.returncode == 0, done.stderr
    import json
    result = json.loads(done.stdout)
    assert result['kind'] == 'table' and len(result['items']) == 9
    assert result['parameters'][0]['name'] == 'control.gain_v_per_m'
    assert load_params(out).control.gain_v_per_m == pytest.approx(
        result['parameters'][0]['value'])
