"""Physics of the plant core, each against an answer derived independently of the code."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from tests.helpers.model import paper, with_options
from pneu_twin.model import kernel
from pneu_twin.model.closed_loop import StepScenario, simulate, simulate_batch
from pneu_twin.model.plant import CommandError, Plant
from pneu_twin.study.sizes import l9_param_sets


def run_open_loop(plant: Plant, voltage_a: float, voltage_b: float, seconds: float):
    for _ in range(int(round(seconds / plant.period_s))):
        reading = plant.step(voltage_a, voltage_b)
    return reading


def test_at_rest_with_spools_centred_nothing_moves():
    # vented chambers with the atmosphere on the rod: every force is exactly zero
    params = with_options(paper(), rod_atmospheric_force=True)
    plant = Plant(params)
    before = plant.state_vector
    run_open_loop(plant, 5.0, 5.0, 1.0)
    after = plant.state_vector
    assert np.array_equal(after, before)
    assert np.all(plant.mass_in_kg == 0.0)


def test_choked_filling_of_a_blocked_chamber_matches_the_analytic_rate():
    # Valve A fully to retract: the rod side fills from supply while the piston is
    # held on its 0 stop.  While P2 / P_s <= b the flow is choked and constant, so
    # dP2/dt = kappa R T rho_0 C P_s / V2 exactly.  (Atmosphere on the rod, so the
    # vented start has no outward force that would lift the piston off its stop.)
    params = with_options(paper(), rod_atmospheric_force=True)
    cyl, gas = params.cylinder_a, params.gas
    volume = cyl.area_rod_m2 * (cyl.dead_length_m + cyl.stroke_m)
    rate = (gas.kappa * gas.gas_constant_j_kg_k * gas.temperature_k
            * gas.reference_density_kg_m3 * cyl.valve.sonic_conductance_m3_s_pa
            * cyl.supply_pressure_pa / volume)
    plant = Plant(params)
    p0 = plant.reading().a.pressure_rod_pa
    choked_until = cyl.valve.critical_pressure_ratio * cyl.supply_pressure_pa
    steps = 0
    while True:
        reading = plant.step(0.0, 5.0)
        if reading.a.pressure_rod_pa > choked_until:
            break
        steps += 1
        assert reading.a.position_m == 0.0
        assert math.isclose(reading.a.pressure_rod_pa, p0 + rate * reading.t_s, rel_tol=1e-9)
    assert steps > 5   # the check above ran in the choked regime
    assert plant.reading().a.pressure_cap_pa == pytest.approx(cyl.exhaust_pressure_pa, rel=1e-12)


@pytest.mark.parametrize('voltage', [10.0, 6.0, 0.0, 3.5])
def test_mass_bookkeeping_in_isothermal_chambers(voltage):
    # With kappa = 1 a chamber's air mass is P V / (R T); the integrated flow into
    # each chamber must equal its change.  (With kappa = 1.4 the paper's pressure law
    # describes adiabatic chambers whose temperature it does not track, so P V / (R T)
    # is not their mass; see the README.)
    params = replace(paper(), gas=replace(paper().gas, kappa=1.0))
    plant = Plant(params)
    gas = params.gas

    def masses():
        s = plant.state_vector
        out = []
        for o, cyl in ((0, params.cylinder_a), (kernel.STATE_AXIS, params.cylinder_b)):
            x = s[o + kernel.X]
            v1 = cyl.area_cap_m2 * (cyl.dead_length_m + x)
            v2 = cyl.area_rod_m2 * (cyl.dead_length_m + cyl.stroke_m - x)
            out += [s[o + kernel.P1] * v1, s[o + kernel.P2] * v2]
        return np.array(out) / (gas.gas_constant_j_kg_k * gas.temperature_k)

    m0 = masses()
    run_open_loop(plant, voltage, 10.0 - voltage, 1.5)
    delivered = plant.mass_in_kg[0]
    change = masses() - m0
    scale = np.abs(delivered).max()
    assert scale > 1e-4   # air really moved
    np.testing.assert_allclose(change, delivered, rtol=0, atol=1e-4 * scale)


def test_spool_fully_open_drives_to_the_end_stop_with_supply_and_exhaust():
    params = paper()
    plant = Plant(params)
    reading = run_open_loop(plant, 10.0, 10.0, 4.0)
    for axis, cyl in ((reading.a, params.cylinder_a), (reading.b, params.cylinder_b)):
        assert axis.position_m == cyl.stroke_m
        assert axis.velocity_m_s == 0.0
        assert axis.pressure_cap_pa == pytest.approx(cyl.supply_pressure_pa, rel=1e-3)
        assert axis.pressure_rod_pa == pytest.approx(cyl.exhaust_pressure_pa, rel=1e-3)
        # the stop carries the whole pneumatic force, which pushes into it
        force = cyl.area_cap_m2 * axis.pressure_cap_pa - cyl.area_rod_m2 * axis.pressure_rod_pa
        expected = cyl.area_cap_m2 * cyl.supply_pressure_pa - cyl.area_rod_m2 * cyl.exhaust_pressure_pa
        assert force == pytest.approx(expected, rel=2e-3)
        assert force > cyl.friction.coulomb_n + cyl.friction.breakaway_n


def test_pistons_never_leave_the_stroke_and_pressures_stay_physical():
    plant = Plant(paper())
    lows, highs = [], []
    for voltage in (0.0, 10.0, 0.0, 10.0):
        for _ in range(800):
            r = plant.step(voltage, 10.0 - voltage)
            for axis, cyl in ((r.a, plant.params.cylinder_a), (r.b, plant.params.cylinder_b)):
                assert 0.0 <= axis.position_m <= cyl.stroke_m
                lows.append(min(axis.pressure_cap_pa, axis.pressure_rod_pa))
                highs.append(max(axis.pressure_cap_pa, axis.pressure_rod_pa))
    # expansion may pull a chamber a little below exhaust, never to vacuum
    assert min(lows) > 0.3e5
    assert max(highs) < 6.0e5 * 1.05


def test_paper_step_ends_at_rest_or_closing_in_with_a_near_90_and_b_near_10_mm():
    result = simulate(paper(), StepScenario(setpoint_m=0.1, duration_s=5.0))
    x_a, x_b = result.states[-1, kernel.X], result.states[-1, kernel.STATE_AXIS + kernel.X]
    # P control against exact static friction: each axis either stops where the valve,
    # opened in proportion to the error (0.2 % per mm at 10 V/m), has not yet built the
    # pressure difference that breaks it away again, or closes in on its setpoint,
    # sliding slowly as the nearly closed valve feeds it (never away from it).
    # 2.5 mm still catches a wrong split (50/50 would be 40 mm off).
    for offset, target in ((0, 0.090), (kernel.STATE_AXIS, 0.010)):
        x, v = result.states[-1, offset + kernel.X], result.states[-1, offset + kernel.V]
        assert abs(v) < 1e-3 and v * (target - x) >= 0.0, (x, v)
    assert x_a == pytest.approx(0.090, abs=2.5e-3)
    assert x_b == pytest.approx(0.010, abs=2.5e-3)
    assert result.total_m[-1] == pytest.approx(0.100, abs=5e-3)


def test_batch_of_the_l9_trials_equals_each_single_run():
    sets = l9_param_sets(paper())
    assert len(sets) == 9
    scenario = StepScenario(setpoint_m=0.1, duration_s=1.0)
    batch = simulate_batch(sets, scenario)
    for params, result in zip(sets, batch):
        single = simulate(params, scenario)
        assert np.array_equal(single.states, result.states), params.name


def test_commands_outside_0_to_10_volts_never_reach_the_physics():
    plant = Plant(paper())
    before = plant.state_vector
    for bad in (float('nan'), float('inf'), -0.1, 10.5):
        with pytest.raises(CommandError, match=r'voltage_a .* \[0, 10\] V'):
            plant.step(bad, 5.0)
        with pytest.raises(CommandError, match=r'voltage_b'):
            plant.step(5.0, bad)
    assert np.array_equal(plant.state_vector, before)
    assert plant.steps == 0
