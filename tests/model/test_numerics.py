"""The integrator: convergence, order, flow function, options, validation.

Agreement with the event-driven reference is in test_stick_slip.py.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tests.helpers.model import paper, with_options, with_valves
from pneu_twin.model import kernel
from pneu_twin.model.closed_loop import StepScenario, simulate
from pneu_twin.model.params import ParameterError, load_params, params_from_dict
from pneu_twin.model.plant import DEFAULT_REST_SUBSTEP_S, DEFAULT_SUBSTEP_S, Plant

STEP = StepScenario(setpoint_m=0.1, duration_s=5.0)


def test_halving_the_substep_moves_the_100mm_response_by_under_0_05_mm():
    # both substeps: the one while anything moves and the one while both pistons rest;
    # the end (issue 10's criterion) and every instant of the response
    coarse = simulate(paper(), STEP)
    fine = simulate(paper(), STEP, substep_s=DEFAULT_SUBSTEP_S / 2,
                    rest_substep_s=DEFAULT_REST_SUBSTEP_S / 2)
    assert abs(coarse.total_m[-1] - fine.total_m[-1]) < 5e-5
    for column in (kernel.X, kernel.STATE_AXIS + kernel.X):
        assert abs(coarse.states[-1, column] - fine.states[-1, column]) < 5e-5
        assert np.abs(coarse.states[:, column] - fine.states[:, column]).max() < 5e-5
    assert np.abs(coarse.total_m - fine.total_m).max() < 5e-5


def test_the_stick_slip_staircase_converges_too():
    # paper-as-read's 200 N break-away on 30 N Coulomb: jumps after each stick, where
    # the Stribeck drop amplifies differences most
    params = load_params('paper-as-read')
    coarse = simulate(params, STEP)
    fine = simulate(params, STEP, substep_s=DEFAULT_SUBSTEP_S / 2,
                    rest_substep_s=DEFAULT_REST_SUBSTEP_S / 2)
    assert abs(coarse.total_m[-1] - fine.total_m[-1]) < 5e-5
    assert np.abs(coarse.total_m - fine.total_m).max() < 1e-4


def test_the_long_substeps_at_rest_change_nothing_that_matters():
    # periods with both pistons at rest in one 1 ms substep, or in 10 like the others
    fast = simulate(paper(), STEP)
    uniform = simulate(paper(), STEP, rest_substep_s=DEFAULT_SUBSTEP_S)
    assert np.abs(fast.total_m - uniform.total_m).max() < 1e-6


def test_second_order_where_the_motion_is_smooth():
    # open loop, A sliding one way the whole time (no stick, no stop): errors against a
    # much finer run shrink about 4x per halving of the substep
    # the values as read: their 230 N static friction lets A start late and then slide
    params = with_options(load_params('paper-as-read'), rod_atmospheric_force=True)

    def end_state(substep):
        plant = Plant(params, substep_s=substep, rest_substep_s=substep)
        for _ in range(150):
            plant.step(5.8, 5.0)
        return plant.state_vector

    reference = end_state(2.5e-6)
    assert reference[kernel.V] > 0.02   # A really moves
    errors = [abs(end_state(h)[kernel.X] - reference[kernel.X]) for h in (2e-4, 1e-4, 5e-5)]
    assert errors[0] > errors[1] > errors[2] > 0.0
    assert errors[0] / errors[1] > 3.0 and errors[1] / errors[2] > 3.0, errors


def test_flow_function_is_iso_6358_and_the_laminar_branch_is_continuous():
    b = 0.28
    assert kernel.flow_function(0.0, b, 0.0) == 1.0
    assert kernel.flow_function(b, b, 0.0) == 1.0
    assert kernel.flow_function(1.0, b, 0.0) == 0.0
    r = 0.64
    assert kernel.flow_function(r, b, 0.0) == pytest.approx(math.sqrt(1 - ((r - b) / (1 - b)) ** 2))
    r_lam = 0.999
    at = kernel.flow_function(r_lam, b, 0.0)
    assert kernel.flow_function(r_lam, b, r_lam) == pytest.approx(at)
    assert kernel.flow_function(r_lam + 1e-12, b, r_lam) == pytest.approx(at, rel=1e-6)
    # linear to zero: half way between r_lam and 1 gives half the flow
    assert kernel.flow_function((r_lam + 1) / 2, b, r_lam) == pytest.approx(at / 2)


def test_laminar_branch_changes_the_run_only_near_pressure_ratio_one():
    plain = simulate(paper(), StepScenario(0.1, 1.0))
    laminar = simulate(with_valves(paper(), laminar_pressure_ratio=0.999), StepScenario(0.1, 1.0))
    diff = np.abs(plain.total_m - laminar.total_m).max()
    assert 0.0 < diff < 2e-3


def test_spool_lag_follows_its_first_order_time_constant():
    tau = 0.01
    plant = Plant(with_valves(paper(), spool_time_constant_s=tau))
    for _ in range(10):   # 10 ms = one time constant
        plant.step(10.0, 5.0)
    xr = plant.state_vector[kernel.XR]
    assert xr == pytest.approx(1.0 - math.exp(-1.0), rel=1e-9)


def test_rod_atmospheric_force_acts_on_the_rod_cross_section():
    cyl = paper().cylinder_a
    vec_off = np.zeros(kernel.N_PARAMS)
    params_on = with_options(paper(), rod_atmospheric_force=True)
    params_off = with_options(paper(), rod_atmospheric_force=False)
    from pneu_twin.model.packing import pack
    on, off = pack(params_on), pack(params_off)
    p1, p2 = 3e5, 2e5
    f_on = kernel.pneumatic_force(p1, p2, on, kernel.AXIS_A)
    f_off = kernel.pneumatic_force(p1, p2, off, kernel.AXIS_A)
    assert f_off - f_on == pytest.approx(1e5 * (cyl.area_cap_m2 - cyl.area_rod_m2))
    del vec_off


def test_coupled_and_paper_dynamics_agree_while_b_moves_with_a():
    # With B held by its friction the two moving bodies move as one: Newton on both
    # bodies reduces to eq. (5).  A mild command keeps B's inertial load below its
    # static friction.
    base = with_options(paper(), rod_atmospheric_force=True)
    runs = {}
    for dynamics in ('paper', 'coupled'):
        plant = Plant(with_options(base, dynamics=dynamics))
        for _ in range(300):
            reading = plant.step(5.6, 5.0)
        runs[dynamics] = reading
    assert runs['paper'].a.position_m > 5e-3
    assert runs['coupled'].a.position_m == pytest.approx(runs['paper'].a.position_m, rel=0.02)
    assert abs(runs['coupled'].b.position_m) < 1e-4


BAD_FIELDS = [
    (('cylinder_a', 'area_cap_m2'), 0.0, r'cylinder_a\.area_cap_m2 = 0\.0 is outside the allowed range \(0\.0'),
    (('cylinder_a', 'area_rod_m2'), 70e-4, r'cylinder_a\.area_rod_m2 .* allowed range \(0\.0, 0\.0064\)'),
    (('cylinder_b', 'stroke_m'), -0.1, r'cylinder_b\.stroke_m'),
    (('cylinder_a', 'supply_pressure_pa'), 0.9e5, r'cylinder_a\.supply_pressure_pa = 90000\.0 .* \(100000\.0'),
    (('cylinder_a', 'exhaust_pressure_pa'), 0.0, r'cylinder_a\.exhaust_pressure_pa'),
    (('cylinder_b', 'valve', 'critical_pressure_ratio'), 1.0, r'critical_pressure_ratio = 1\.0 .* \(0\.0, 1\.0\)'),
    (('cylinder_b', 'valve', 'critical_pressure_ratio'), 0.0, r'critical_pressure_ratio'),
    (('cylinder_a', 'valve', 'sonic_conductance_m3_s_pa'), -1e-8, r'sonic_conductance_m3_s_pa'),
    (('load_mass_kg',), 0.0, r'load_mass_kg = 0\.0'),
    (('cylinder_a', 'piston_mass_kg'), float('nan'), r'cylinder_a\.piston_mass_kg = nan must be a finite number'),
    (('body_mass_b_kg',), float('inf'), r'body_mass_b_kg = inf must be a finite number'),
    (('cylinder_a', 'friction', 'coulomb_n'), -1.0, r'friction\.coulomb_n'),
    (('options', 'dynamics'), 'newton', r"options\.dynamics = 'newton' must be one of paper, coupled"),
    (('initial', 'position_a_m'), 0.5, r'initial\.position_a_m = 0\.5 .* \[0\.0, 0\.3\]'),
    (('cylinder_a', 'stroke_m'), '0.3', r"cylinder_a\.stroke_m = '0\.3' must be a finite number"),
    (('cylinder_a', 'valve', 'dead_zone_v'), 5.0, r'cylinder_a\.valve\.dead_zone_v = 5\.0 .* \[0\.0, 5\.0\)'),
    (('cylinder_b', 'valve', 'dead_zone_v'), -0.1, r'cylinder_b\.valve\.dead_zone_v = -0\.1 .* \[0\.0, 5\.0\)'),
]


@pytest.mark.parametrize('path, value, message', BAD_FIELDS,
                         ids=['.'.join(p) + '=' + repr(v) for p, v, _ in BAD_FIELDS])
def test_invalid_parameters_are_refused_with_field_and_range(path, value, message):
    data = paper().to_dict()
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ParameterError, match=message):
        params_from_dict(data)


def test_unknown_and_missing_keys_are_refused(tmp_path):
    data = paper().to_dict()
    data['cylinder_a']['bore_m'] = 0.05
    with pytest.raises(ParameterError, match=r'cylinder_a\.bore_m: unknown parameter'):
        params_from_dict(data)
    # the regularised friction is gone; an old parameter file says so
    data = paper().to_dict()
    data['cylinder_b']['friction']['regularisation_velocity_m_s'] = 1e-3
    with pytest.raises(ParameterError, match=r'friction\.regularisation_velocity_m_s: unknown'):
        params_from_dict(data)
    bad = tmp_path / 'bad.yaml'
    bad.write_text('cylinder_a: {area_cap_m2: 1.0e-3}\n')
    with pytest.raises(ParameterError, match='cylinder_a'):
        load_params(bad)
    with pytest.raises(ParameterError, match="preset 'nope' does not exist"):
        load_params('nope')


def test_the_paper_preset_round_trips_through_a_parameter_file(tmp_path):
    import yaml
    path = tmp_path / 'mine.yaml'
    path.write_text(yaml.safe_dump(paper().to_dict()))
    assert load_params(path) == paper()
