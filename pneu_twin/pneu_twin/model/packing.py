"""Translate :class:`PlantParams` into the kernel's flat vectors (and back to names)."""
from __future__ import annotations

import numpy as np

from . import kernel as k
from .params import CylinderParams, PlantParams


def _pack_axis(vec: np.ndarray, base: int, cyl: CylinderParams) -> None:
    valve, fr = cyl.valve, cyl.friction
    vec[base + k.A1] = cyl.area_cap_m2
    vec[base + k.A2] = cyl.area_rod_m2
    vec[base + k.STROKE] = cyl.stroke_m
    vec[base + k.L0] = cyl.dead_length_m
    vec[base + k.M_PISTON] = cyl.piston_mass_kg
    vec[base + k.P_SUPPLY] = cyl.supply_pressure_pa
    vec[base + k.P_EXHAUST] = cyl.exhaust_pressure_pa
    vec[base + k.C_SONIC] = valve.sonic_conductance_m3_s_pa
    vec[base + k.B_CRIT] = valve.critical_pressure_ratio
    vec[base + k.R_LAMINAR] = valve.laminar_pressure_ratio
    vec[base + k.TAU_SPOOL] = valve.spool_time_constant_s
    vec[base + k.DEAD_ZONE] = valve.dead_zone_v
    vec[base + k.F_VISC] = fr.viscous_n_s_m
    vec[base + k.F_COUL] = fr.coulomb_n
    vec[base + k.F_BREAK] = fr.breakaway_n
    vec[base + k.V_STRIBECK] = fr.stribeck_velocity_m_s
    vec[base + k.K_SEAL] = fr.seal_coefficient_m2


def pack(params: PlantParams) -> np.ndarray:
    """The kernel's parameter vector (length ``kernel.N_PARAMS``) of one validated set."""
    vec = np.zeros(k.N_PARAMS)
    _pack_axis(vec, k.AXIS_A, params.cylinder_a)
    _pack_axis(vec, k.AXIS_B, params.cylinder_b)
    vec[k.M_BODY_B] = params.body_mass_b_kg
    vec[k.M_LOAD] = params.load_mass_kg
    vec[k.KAPPA] = params.gas.kappa
    vec[k.R_GAS] = params.gas.gas_constant_j_kg_k
    vec[k.T_GAS] = params.gas.temperature_k
    vec[k.RHO0] = params.gas.reference_density_kg_m3
    vec[k.DYN_COUPLED] = 1.0 if params.options.dynamics == 'coupled' else 0.0
    vec[k.ROD_ATM] = 1.0 if params.options.rod_atmospheric_force else 0.0
    vec[k.P_ATM] = params.options.atmospheric_pressure_pa
    vec[k.SEAL_DISSIPATIVE] = 1.0 if params.options.seal_term == 'dissipative' else 0.0
    return vec


def initial_state(params: PlantParams) -> np.ndarray:
    """The kernel's state vector at t = 0: pistons at rest, spools centred."""
    state = np.zeros(k.N_STATE)
    init = params.initial
    for offset, cyl, x0 in ((0, params.cylinder_a, init.position_a_m),
                            (k.STATE_AXIS, params.cylinder_b, init.position_b_m)):
        pressure = cyl.exhaust_pressure_pa if init.pressure_pa is None else init.pressure_pa
        state[offset + k.X] = x0
        state[offset + k.P1] = pressure
        state[offset + k.P2] = pressure
    return state
