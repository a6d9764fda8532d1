"""Exact static friction: no creep, break-away at the force, dissipation, and the stepper
against the independent event-driven reference (``model/event_reference.py``)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from tests.helpers.model import motion_intervals, paper, with_friction, with_options, with_valves
from pneu_control.logic import p_law_voltage
from pneu_twin.model import kernel
from pneu_twin.model.closed_loop import StepScenario, simulate
from pneu_twin.model.event_reference import simulate_events
from pneu_twin.model.params import load_params
from pneu_twin.model.plant import Plant

CONTROL_PERIOD_S = 1e-3
A_COLUMNS = (kernel.X, kernel.V)
B_COLUMNS = (kernel.STATE_AXIS + kernel.X, kernel.STATE_AXIS + kernel.V)


def static_friction(cyl) -> float:
    """Coulomb plus break-away [N] (the static friction without the seal term)."""
    return cyl.friction.coulomb_n + cyl.friction.breakaway_n


def piston_force(params, cyl, p1, p2):
    """Net pneumatic force on a piston [N], written out here from eqs. (2)-(3) and the
    options: the atmosphere on the rod cross-section and the printed seal term if chosen."""
    force = cyl.area_cap_m2 * p1 - cyl.area_rod_m2 * p2
    if params.options.rod_atmospheric_force:
        force = force - params.options.atmospheric_pressure_pa * (cyl.area_cap_m2 - cyl.area_rod_m2)
    if params.options.seal_term == 'printed':
        force = force - cyl.friction.seal_coefficient_m2 * (p1 - p2)
    return force


def static_level(params, cyl, p1, p2):
    """Static friction L(0) [N] at the chamber pressures (the dissipative seal adds
    k_p |P_1 - P_2| to it)."""
    level = static_friction(cyl)
    if params.options.seal_term == 'dissipative':
        level = level + cyl.friction.seal_coefficient_m2 * np.abs(p1 - p2)
    return level


def test_a_break_away_no_chamber_can_overcome_holds_both_pistons_exactly():
    # 5000 N against at most A1 Ps - A2 Pe = 3390 N (A) and 1320 N (B)
    params = with_friction(paper(), breakaway_n=5000.0)
    result = simulate(params, StepScenario(setpoint_m=0.1, duration_s=10.0))
    for x_col, v_col in (A_COLUMNS, B_COLUMNS):
        assert np.abs(result.states[:, x_col]).max() < 1e-6
        assert np.all(result.states[:, v_col] == 0.0)
    # the valves did drive the chambers: the cap side of A reached supply pressure
    assert result.states[-1, kernel.P1] > 0.95 * params.cylinder_a.supply_pressure_pa
    assert np.all(result.friction_work_j == 0.0)


def test_vented_cylinder_a_under_its_190_n_rest_force_stays_exactly_put():
    # Without the rod's atmospheric force (the paper's choice, kept in paper-as-read) a
    # vented A feels (A1 - A2) P_e = 190 N outward, below its 230 N static friction as
    # read: it must not move.
    params = load_params('paper-as-read')
    cyl = params.cylinder_a
    assert not params.options.rod_atmospheric_force
    assert (cyl.area_cap_m2 - cyl.area_rod_m2) * cyl.exhaust_pressure_pa < static_friction(cyl)
    plant = Plant(params)
    before = plant.state_vector
    for _ in range(2000):
        plant.step(5.0, 5.0)
    assert np.array_equal(plant.state_vector, before)


def test_the_paper_preset_balances_a_vented_cylinder_and_without_the_rod_atmosphere_it_would_not():
    # The paper preset's fitted static friction (126 N) is below the 190 N that the
    # missing rod atmosphere would leave on a vented A; with the atmosphere on the rod
    # (the preset's choice) the net force at rest is zero and both pistons stay exactly put.
    params = paper()
    cyl = params.cylinder_a
    pe = cyl.exhaust_pressure_pa
    assert params.options.rod_atmospheric_force
    assert piston_force(params, cyl, pe, pe) == pytest.approx(0.0, abs=1e-9)
    plant = Plant(params)
    before = plant.state_vector
    for _ in range(2000):
        plant.step(5.0, 5.0)
    assert np.array_equal(plant.state_vector, before)
    without = with_options(params, rod_atmospheric_force=False)
    assert piston_force(without, cyl, pe, pe) > static_level(without, cyl, pe, pe)
    plant = Plant(without)
    for _ in range(2000):
        plant.step(5.0, 5.0)
    assert plant.state_vector[kernel.X] > 1e-3   # it slides out under the 190 N


def test_the_1mm_step_never_walks_away_from_its_setpoint():
    # The regularised friction let A walk from 0.9 mm to 3.6 mm (5 s) and 4.5 mm (10 s)
    # under a force below static friction.  Now each axis only ever closes in on its
    # setpoint, never passes it, and ends on it: A jumps, then slides slowly as its nearly
    # closed valve feeds it (flow, not creep); B, whose 0.1 mm error opens its valve by
    # 0.02 %, rests until that trickle has built a force above its static friction.
    result = simulate(paper(), StepScenario(setpoint_m=0.001, duration_s=10.0))
    for column, target in ((kernel.X, 0.9e-3), (kernel.STATE_AXIS + kernel.X, 0.1e-3)):
        x = result.states[:, column]
        error = np.abs(x - target)
        assert np.all(np.diff(error) <= 1e-12)   # only ever closer
        assert np.all(x <= target)                # never past it
        assert error[-1] < 1e-6
        assert x[-1] > 0.0                        # it did move


def _cap_force(params, state) -> float:
    """Net pneumatic force on A [N] from the chamber pressures."""
    return piston_force(params, params.cylinder_a, state[kernel.P1], state[kernel.P2])


def _level(params, state) -> float:
    return static_level(params, params.cylinder_a, state[kernel.P1], state[kernel.P2])


def _force_ramp(dynamics: str, plateau_ratio: float, seconds: float):
    """Open loop: A's cap side fills slowly (valve just open) towards a supply pressure
    whose force plateau is ``plateau_ratio`` times A's static friction."""
    base = with_options(paper(), rod_atmospheric_force=True, dynamics=dynamics)
    cyl = base.cylinder_a
    # plateau (P_1 = P_s, rod side vented): printed seal (A1 - k)(P_s - P_e) = r F_s;
    # dissipative A1 (P_s - P_e) = r (F_s + k (P_s - P_e))
    k_seal = cyl.friction.seal_coefficient_m2
    k_eff = k_seal if base.options.seal_term == 'printed' else plateau_ratio * k_seal
    supply = cyl.exhaust_pressure_pa + plateau_ratio * static_friction(cyl) / (
        cyl.area_cap_m2 - k_eff)
    params = replace(base, cylinder_a=replace(cyl, supply_pressure_pa=supply))
    plant = Plant(params)
    states = [plant.state_vector]
    for _ in range(int(round(seconds / CONTROL_PERIOD_S))):
        plant.step(5.1, 5.0)
        states.append(plant.state_vector)
    return params, np.array(states)


@pytest.mark.parametrize('dynamics', ['paper', 'coupled'])
def test_a_force_ramp_just_below_break_away_never_moves_the_piston(dynamics):
    params, states = _force_ramp(dynamics, 0.98, 3.0)
    forces = np.array([_cap_force(params, s) - _level(params, s) for s in states])
    assert forces.max() > -0.03 * static_friction(params.cylinder_a)   # it came close
    assert np.all(states[:, kernel.X] == 0.0) and np.all(states[:, kernel.V] == 0.0)


@pytest.mark.parametrize('dynamics', ['paper', 'coupled'])
def test_a_force_ramp_just_above_break_away_starts_within_one_control_period(dynamics):
    params, states = _force_ramp(dynamics, 1.02, 3.0)
    excess = np.array([_cap_force(params, s) - _level(params, s) for s in states])
    crossing = int(np.argmax(excess > 0.0))
    assert crossing > 100   # a slow ramp, resolved by many control periods
    moving = (states[:, kernel.X] != 0.0) | (states[:, kernel.V] != 0.0)
    start = int(np.argmax(moving))
    assert moving.any()
    # at instant crossing - 1 the force was still within static friction: at rest then;
    # by instant crossing + 1 (one period after the force exceeded it) moving
    assert crossing <= start <= crossing + 1, (crossing, start)


def test_friction_never_delivers_work_and_the_energy_balance_closes():
    # one substep per step, P law applied every step; the kernel's friction work per
    # substep must be >= 0, and kinetic energy = pneumatic work - friction work
    params = paper()
    h = 1e-4
    plant = Plant(params, period_s=h, substep_s=h, rest_substep_s=h)
    gain = params.control.gain_v_per_m
    masses = (params.load_mass_kg + params.cylinder_a.piston_mass_kg + params.body_mass_b_kg
              + params.cylinder_b.piston_mass_kg,
              params.load_mass_kg + params.cylinder_b.piston_mass_kg)
    states, work = [plant.state_vector], [plant.friction_work_j[0].copy()]
    for _ in range(6000):   # 0.6 s: the first two jumps of A and one of B, no end stop hit
        s = states[-1]
        plant.step(p_law_voltage(gain, 0.09, s[kernel.X]),
                   p_law_voltage(gain, 0.01, s[kernel.STATE_AXIS + kernel.X]))
        states.append(plant.state_vector)
        work.append(plant.friction_work_j[0].copy())
    states, work = np.array(states), np.array(work)
    increments = np.diff(work, axis=0)
    assert increments.min() >= 0.0
    for i, (cyl, offset) in enumerate(((params.cylinder_a, 0),
                                       (params.cylinder_b, kernel.STATE_AXIS))):
        x, v = states[:, offset + kernel.X], states[:, offset + kernel.V]
        p1, p2 = states[:, offset + kernel.P1], states[:, offset + kernel.P2]
        force = piston_force(params, cyl, p1, p2)
        pneumatic_work = np.sum(0.5 * (force[1:] + force[:-1]) * np.diff(x))
        kinetic = 0.5 * masses[i] * (v[-1] ** 2 - v[0] ** 2)
        path = np.abs(np.diff(x)).sum()
        assert path > 1e-3   # the axis really slid
        # sliding friction is at least Coulomb's: work >= F_c x path (the Stribeck peak,
        # the viscous and seal terms add to it)
        assert work[-1, i] >= 0.999 * cyl.friction.coulomb_n * path
        assert kinetic == pytest.approx(pneumatic_work - work[-1, i], abs=0.01 * work[-1, i])


# --- the stepper against the event-driven reference ------------------------------------

def _compare(ours, ref, travel_tol_m=1e-4, time_tol_s=3e-3):
    for x_col, v_col in (A_COLUMNS, B_COLUMNS):
        assert np.abs(ours.states[:, x_col] - ref.states[:, x_col]).max() < travel_tol_m
        mine = motion_intervals(ours.t_s, ours.states[:, x_col], ours.states[:, v_col])
        theirs = motion_intervals(ref.t_s, ref.states[:, x_col], ref.states[:, v_col])
        assert len(mine) == len(theirs), (mine, theirs)
        for (s0, e0), (s1, e1) in zip(mine, theirs):
            assert abs(s0 - s1) <= time_tol_s and abs(e0 - e1) <= time_tol_s, (mine, theirs)


@pytest.fixture(scope='module')
def paper_step_runs():
    scenario = StepScenario(setpoint_m=0.1, duration_s=3.0)
    return simulate(paper(), scenario), simulate_events(paper(), scenario)


def test_paper_step_stick_slip_agrees_with_the_event_reference(paper_step_runs):
    ours, ref = paper_step_runs
    jumps_a = motion_intervals(ours.t_s, ours.states[:, kernel.X], ours.states[:, kernel.V])
    jumps_b = motion_intervals(ours.t_s, ours.states[:, B_COLUMNS[0]], ours.states[:, B_COLUMNS[1]])
    assert len(jumps_a) >= 3 and len(jumps_b) >= 2   # really a stick-slip run
    _compare(ours, ref)


def test_1mm_step_agrees_with_the_event_reference():
    scenario = StepScenario(setpoint_m=0.001, duration_s=2.0)
    ours, ref = simulate(paper(), scenario), simulate_events(paper(), scenario)
    assert len(motion_intervals(ours.t_s, ours.states[:, kernel.X],
                                ours.states[:, kernel.V], min_travel_m=1e-7)) >= 1
    _compare(ours, ref, travel_tol_m=1e-5)


def test_coupled_dynamics_closed_loop_agrees_with_the_event_reference():
    # With the regularised friction this diverged by ~5 mm between integrators
    # (an expected failure); with exact friction it is not hypersensitive.
    params = with_options(paper(), dynamics='coupled')
    scenario = StepScenario(setpoint_m=0.1, duration_s=1.5)
    ours, ref = simulate(params, scenario), simulate_events(params, scenario)
    assert np.abs(ours.total_m - ref.total_m).max() < 1e-4
    _compare(ours, ref)


def test_coupled_dynamics_open_loop_agrees_with_the_event_reference():
    # B's body riding on A's rod, B starting on its stop, A's valve open
    params = with_options(paper(), dynamics='coupled')
    scenario = StepScenario(setpoint_m=0.1, duration_s=0.5)
    ref = simulate_events(params, scenario, open_loop_v=(6.0, 5.0))
    plant = Plant(params)
    ours = [plant.state_vector]
    for _ in range(500):
        plant.step(6.0, 5.0)
        ours.append(plant.state_vector)
    ours = np.array(ours)
    assert ref.states[-1, kernel.X] > 0.1   # A really travelled
    for column in (kernel.X, kernel.STATE_AXIS + kernel.X):
        assert np.abs(ours[:, column] - ref.states[:, column]).max() < 2e-5


def test_valve_dead_zone_closes_the_spool_and_rescales_the_opening():
    d = 0.5
    for u, expected in ((5.0, 0.0), (5.4, 0.0), (4.5, 0.0), (5.5, 0.0), (10.0, 1.0),
                        (0.0, -1.0), (7.75, 2.25 / 4.5), (2.75, -1.75 / 4.5)):
        assert kernel.spool_target(u, d) == pytest.approx(expected, abs=1e-15)
    assert kernel.spool_target(6.0, 0.0) == pytest.approx(0.2)
    # in the plant: 5.4 V does nothing, 6 V fills A's cap side; the reference agrees
    params = with_options(with_valves(paper(), dead_zone_v=d), rod_atmospheric_force=True)
    plant = Plant(params)
    for _ in range(200):
        plant.step(5.4, 5.0)
    assert np.all(plant.mass_in_kg == 0.0)
    scenario = StepScenario(setpoint_m=0.1, duration_s=0.3)
    ref = simulate_events(params, scenario, open_loop_v=(6.0, 5.0))
    plant.reset()
    pressures, positions = [plant.state_vector[kernel.P1]], [plant.state_vector[kernel.X]]
    for _ in range(300):
        plant.step(6.0, 5.0)
        pressures.append(plant.state_vector[kernel.P1])
        positions.append(plant.state_vector[kernel.X])
    # air really flowed: the cap side reached the break-away pressure of A
    # (P_e + static friction / A1, the rod side vented), so the run includes the start
    cyl = params.cylinder_a
    assert max(pressures) > cyl.exhaust_pressure_pa + 0.95 * static_friction(cyl) / cyl.area_cap_m2
    start = int(np.argmax(np.array(positions) != 0.0))
    assert start > 10
    # at rest the fill is the same ODE in both: to round-off of the two integrators;
    # once A slides, to the stepper's accuracy (positions as in _compare)
    np.testing.assert_allclose(pressures[:start], ref.states[:start, kernel.P1], rtol=1e-5)
    np.testing.assert_allclose(pressures, ref.states[:, kernel.P1], rtol=2e-4)
    assert np.abs(np.array(positions) - ref.states[:, kernel.X]).max() < 1e-4
