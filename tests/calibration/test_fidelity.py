"""`pneu fidelity`: the comparison with the paper's Table IV as a reproducible study.

The full study takes minutes (benchmarks/bench_fidelity.py); here: the command with the
preset reading against `pneu simulate` for the nine sizes (to the bit), its JSON
layout and bad input, and the pieces (readings, bounds, stick counting, the two-term
law's stability, the regime map's effect) against independent computations.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from pneu_twin.calibration import apply_values, resolve_free
from pneu_twin.calibration.residuals import item_params
from pneu_twin.calibration.reference_data import table_reference
from pneu_twin.cli import main as pneu_main
from pneu_twin.model.params import load_params
from pneu_twin.study.sizes import paper_trials, sized_params
from pneu_twin.study.fidelity_metrics import stick_intervals
from pneu_twin.study.fidelity_plausibility import design_bores, friction_bounds, judge
from pneu_twin.study.fidelity_readings import (ReadingError, area_scale_of, reading_names,
                                               select_readings, set_parameter)
from pneu_twin.study.fidelity_regime import p1_effect_s
from pneu_twin.study.fidelity_two_term import two_term_stability
from tests.helpers.processes import run_pneu as pneu

READING_KEYS = {'name', 'params', 'settling_times_s', 'rmse_s', 'optimum', 'f_p1', 'sticks',
                'plausible', 'why'}
TABLE_IV = [2.4, 2.5, 2.6, 2.4, 2.2, 1.8, 1.5, 1.2, 1.4]


@pytest.fixture(scope='module')
def paper_reading(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp('fidelity')
    done = pneu('fidelity', '--reading', 'paper', 'two-term', '--json', '--out', str(out))
    assert done.returncode == 0, done.stderr
    assert 'paper' in done.stderr   # the progress display
    return json.loads(done.stdout)


def test_the_paper_reading_gives_exactly_what_pneu_simulate_gives_at_the_nine_sizes(
        paper_reading, tmp_path, capsys):
    got = paper_reading['readings'][0]
    assert got['name'] == 'paper'
    paper = load_params('paper')
    for trial, levels in enumerate(paper_trials()):
        path = tmp_path / f'trial-{trial + 1}.yaml'
        path.write_text(yaml.safe_dump(sized_params(paper, levels).to_dict()))
        capsys.readouterr()
        assert pneu_main(['simulate', '--params', str(path), '--json']) == 0
        simulated = json.loads(capsys.readouterr().out)['steps'][0]['total']['settling_time_s']
        assert got['settling_times_s'][trial] == simulated, f'trial {trial + 1}'


def test_the_json_has_the_agreed_layout_and_an_rmse_from_its_own_settling_times(paper_reading):
    assert paper_reading['table_iv_s'] == TABLE_IV
    assert [r['name'] for r in paper_reading['readings']] == ['paper', 'two-term']
    for reading in paper_reading['readings']:
        assert READING_KEYS <= set(reading)
    paper = paper_reading['readings'][0]
    times = [5.0 if t is None else t for t in paper['settling_times_s']]
    rmse = math.sqrt(sum((t - o) ** 2 for t, o in zip(times, TABLE_IV)) / 9)
    assert paper['rmse_s'] == pytest.approx(rmse, abs=1e-12)
    assert len(paper['optimum']) == 4 and set(paper['optimum']) <= {1, 2, 3}
    assert isinstance(paper['sticks'], int) and isinstance(paper['plausible'], bool)
    assert paper_reading['paper']['optimum'] == [3, 3, 1, 2]          # Table V
    assert paper_reading['paper']['f_p1'] == pytest.approx(51.3778, abs=1e-3)   # Table VI
    assert paper_reading['paper']['rmse_of_the_mean_s'] == pytest.approx(float(np.std(TABLE_IV)))
    two_term = paper_reading['readings'][1]
    assert two_term['settling_times_s'] is None and two_term['why'].startswith('not evaluated')
    assert 'regime_map' not in paper_reading   # only in the full run


@pytest.mark.parametrize('args, fragment', [
    (['--reading', 'nope'], "--reading 'nope' is not a known reading (known: paper, "),
    (['--reading', 'paper', 'paper'], "--reading 'paper' is given twice"),
    (['--reading', 'paper', '--plot', 'out.jpg'], "--plot 'out.jpg' must end in .png"),
    (['--reading', 'paper', '--report', '/no/such/dir/r.md'], 'does not exist'),
    (['--reading', 'paper', '--jobs', '0'], '--jobs = 0 is outside the allowed range [1, 1000]'),
    (['--starts', '0'], '--starts = 0 is outside the allowed range'),
])
def test_bad_arguments_give_one_line_and_exit_2(args, fragment):
    done = pneu('fidelity', *args)
    assert done.returncode == 2, done.stdout
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('pneu fidelity: error: ')
    assert fragment in lines[0]


def test_readings_are_the_documented_parameter_mappings():
    names = reading_names()
    assert len(names) == len(set(names))
    by_name = {r.name: r for r in select_readings(None)}
    c = by_name['area-1e-4+c-1e-9'].base()
    assert c.cylinder_a.valve.sonic_conductance_m3_s_pa == pytest.approx(1.462e-9)
    assert c.cylinder_b.valve.sonic_conductance_m3_s_pa == pytest.approx(1.462e-9)
    assert by_name['area-1e-5+gain-v-per-mm'].base().control.gain_v_per_m == 1e4
    assert by_name['area-1e-4+gain-v-per-cm'].base().control.gain_v_per_m == 1e3
    assert by_name['area-1e-4+seal-dissipative'].base().options.seal_term == 'dissipative'
    # every reading changes the values as read, not the default preset
    as_read = load_params('paper-as-read')
    assert by_name['area-1e-4'].base().cylinder_a.friction == as_read.cylinder_a.friction
    assert by_name['area-1e-4'].base().options == as_read.options
    rod = by_name['area-1e-4+seal-dissipative+rod-atmosphere'].base().options
    assert rod.rod_atmospheric_force and rod.seal_term == 'dissipative'
    assert by_name['paper'].preset == 'paper' and by_name['paper-as-read'].preset == 'paper-as-read'
    assert by_name['area-1e-5+initial-mid'].base().initial.pressure_pa == 3.5e5
    assert by_name['area-1e-5'].area_scale == 0.1 and by_name['area-1e-4'].area_scale == 1.0
    with pytest.raises(ReadingError, match='known: paper'):
        select_readings(['area-1e-6'])
    # the dead zone is fitted through the calibration's own parameter path
    dead_zone = by_name['area-1e-5+dead-zone']
    assert dead_zone.fit_dead_zone and not dead_zone.not_evaluated
    free = resolve_free(['valve.dead_zone_v'], dead_zone.base(), {'valve.dead_zone_v': (0, 1.5)})
    fitted = apply_values(dead_zone.base(), free, [0.4])
    assert fitted.cylinder_a.valve.dead_zone_v == fitted.cylinder_b.valve.dead_zone_v == 0.4


def test_area_scale_reaches_every_trial_and_is_read_back_from_a_preset():
    paper = load_params('paper')
    reference = table_reference(paper_trials(), TABLE_IV, area_scale=0.1)
    for item, levels in zip(reference.items, paper_trials()):
        scaled, plain = item_params(paper, item), sized_params(paper, levels)
        for cyl in ('cylinder_a', 'cylinder_b'):
            assert getattr(scaled, cyl).area_cap_m2 == pytest.approx(
                0.1 * getattr(plain, cyl).area_cap_m2, rel=1e-15)
            assert getattr(scaled, cyl).area_rod_m2 == pytest.approx(
                0.1 * getattr(plain, cyl).area_rod_m2, rel=1e-15)
    assert area_scale_of(paper) == 1.0
    assert area_scale_of(item_params(paper, reference.items[5])) == 0.1


def test_physical_bounds_follow_the_bores_of_the_study():
    paper = load_params('paper-as-read')
    # 1e-4 m^2: smallest cap 25e-4 m^2 (56.4 mm bore, 1250 N at 5 bar), largest 64e-4 (3200 N)
    bores = design_bores(paper, 1.0)
    bounds = friction_bounds(bores)
    assert bounds['friction.viscous_n_s_m'][1] == pytest.approx(1e4 * math.sqrt(4 * 25e-4 / math.pi))
    assert bounds['friction.coulomb_n'] == pytest.approx((0.005 * 3200.0, 0.15 * 1250.0))
    assert bounds['friction.breakaway_n'][1] == pytest.approx(0.25 * 1250 - 187.5)
    small = friction_bounds(design_bores(paper, 0.1))
    assert small['friction.viscous_n_s_m'][1] == pytest.approx(
        1e4 * math.sqrt(4 * 25e-5 / math.pi))
    # the paper preset: 200 N break-away on 30 N Coulomb is 7.7x static/kinetic
    plausible, why = judge(paper, bores)
    assert not plausible and 'break-away excess 200 N > 2 x Coulomb 30 N' in why
    fine = set_parameter(paper, 'friction.breakaway_n', 40.0)
    assert judge(fine, bores) == (True, 'friction and valve within the physical bounds for '
                                        '56-90 mm bores')
    # a 1/2" valve (C = 1.462e-7) on 18 mm bores: free speed rho0 C R T / A above 10 m/s
    big = set_parameter(fine, 'valve.sonic_conductance_m3_s_pa', 1.462e-7)
    plausible, why = judge(big, design_bores(paper, 0.1))
    speed = 1.225 * 1.462e-7 * 288.0 * 298.0 / 25e-5
    assert not plausible and f'free speed {speed:.3g} m/s > 10' in why


def test_stick_intervals_count_rests_between_motions_only():
    t = np.arange(0, 1.0, 1e-3)
    v = np.zeros_like(t)
    x = np.full_like(t, 0.05)
    x[:50] = 0.0                       # resting at the end stop before it starts: not a stick
    v[50:100] = 0.1                    # moving
    v[100:103] = 0.0                   # stick 1 (3 samples)
    v[103:200] = 0.05
    v[200] = 0.0                       # a one-sample zero crossing: not a stick
    v[201:300] = -0.02
    v[300:400] = 0.0                   # stick 2
    v[400:500] = 0.01
    # rest from 500 on: the final rest is not a stick
    assert stick_intervals(v, x, 0.3) == 2
    assert stick_intervals(np.zeros(100), np.zeros(100), 0.3) == 0
    x_stop = x.copy()
    x_stop[300:400] = 0.3             # the second rest at the far end stop
    assert stick_intervals(v, x_stop, 0.3) == 1


def _iso6358(r: float, b: float) -> float:
    return 1.0 if r <= b else math.sqrt(max(0.0, 1.0 - ((r - b) / (1.0 - b)) ** 2))


def test_the_printed_two_term_law_has_an_unstable_equilibrium_for_negative_opening():
    paper = load_params('paper')
    ps, pe, b, c = 6e5, 1e5, 0.28, 1.462e-8

    def bracket(p: float) -> float:   # C Ps w(P/Ps) - C P w(Pe/P), written out here
        return c * ps * _iso6358(p / ps, b) - c * p * _iso6358(pe / p, b)

    lo, hi = pe * 1.0001, ps * 0.9999
    for _ in range(200):               # bisection for the divider pressure
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if bracket(mid) > 0 else (lo, mid)
    got = two_term_stability(paper)
    assert got['divider_pressure_pa'] == pytest.approx(lo, rel=1e-6)
    assert got['dm_dp_open_positive_kg_s_pa'] < 0 < got['dm_dp_open_negative_kg_s_pa']
    assert got['flow_at_supply_open_negative_kg_s'] > 0
    # An isothermal chamber of fixed volume under x_r = -1, 1 kPa above the divider
    # pressure, integrated here by explicit Euler: the pressure runs to P_s and past it.
    volume, rt, p, dt = 64e-4 * 0.05, 288.0 * 298.0, lo + 1e3, 1e-5
    for _ in range(200000):
        p += dt * rt / volume * (-1.225 * bracket(min(p, ps)))
        if p > ps:
            break
    assert p > ps


def test_the_p1_effect_is_level_3_minus_level_1_with_unsettled_as_the_duration():
    # P1 levels of the L9: 1,1,1,2,2,2,3,3,3 (Table III)
    assert [lv[0] for lv in paper_trials()] == [1, 1, 1, 2, 2, 2, 3, 3, 3]
    assert p1_effect_s(TABLE_IV, 5.0) == pytest.approx((1.5 + 1.2 + 1.4 - 2.4 - 2.5 - 2.6) / 3)
    times = [1.0, 1.0, None, 2.0, 2.0, 2.0, 0.5, 0.5, 0.5]
    assert p1_effect_s(times, 5.0) == pytest.approx(0.5 - 7.0 / 3)


@pytest.mark.parametrize('preset', ['paper', 'paper-fit'])
def test_a_preset_from_the_evidence_still_gives_the_figures_its_header_states(preset):
    # The header was written from the study; a model change that moves the figures must
    # show up here, so the preset is regenerated (or its text corrected) with it.
    from pneu_twin.model.params import PRESET_DIR
    from pneu_twin.study.fidelity_runner import run_reading
    import re
    text = (PRESET_DIR / f'{preset}.yaml').read_text()
    reading = select_readings([preset])[0]
    got = run_reading(reading)
    assert got.settling_times_s is not None, got.why
    if preset == 'paper-fit':
        stated = float(re.search(r'RMSE ([0-9.]+) s', text).group(1))
        assert got.rmse_s == pytest.approx(stated, abs=5e-4)
        assert got.plausible is False and 'IMPLAUSIBLE' in text
    else:
        stated = float(re.search(r'--reading paper` gives RMSE ([0-9.]+) s', text).group(1))
        assert got.rmse_s == pytest.approx(stated, abs=5e-4)
        assert got.plausible is True, got.why
        assert got.unsettled == 0
