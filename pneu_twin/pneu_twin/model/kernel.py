"""The model equations (1)-(16) of one axis, compiled with numba: valve opening,
ISO 6358 mass flow, chamber pressures, pneumatic force, and the mass matrix.

Why numba: the plant node advances the model by one 1 ms control period per
message round, and the studies run hundreds of 5 s responses; an interpreted
right-hand side costs tens of microseconds per evaluation, which would make the
twin slower than the rig it stands for.  The same compiled functions serve the
integrator (:mod:`.integrator`: the plant node, the offline closed loop and the batch
studies all step one model) and the event-driven reference (:mod:`.event_reference`),
which shares these valve, flow and pressure functions but not the friction
(:mod:`.stick_slip`).

Layout of the parameter and state vectors: :mod:`.layout` (re-exported here).
Commands are coil voltages [V], 0-10 V, 5 V centred; they are validated before
they reach this module.
"""
from __future__ import annotations

import math

import numba

from .layout import *  # noqa: F401,F403  (kernel.X, kernel.N_PARAMS, ... for callers)
from .layout import (A1, A2, AXIS_A, AXIS_B, B_CRIT, C_SONIC, DYN_COUPLED, INLINE, JIT, KAPPA, K_SEAL,
                     L0, M_BODY_B, M_LOAD, M_PISTON, P_ATM, P_EXHAUST, P_SUPPLY, RHO0, ROD_ATM,
                     R_GAS, R_LAMINAR, SEAL_DISSIPATIVE, STROKE, T_GAS)


@numba.njit(**JIT)
def flow_function(r, b, r_laminar):
    """ISO 6358 flow function w(r) for pressure ratio r = P_down / P_up in [0, 1].

    Choked (w = 1) for r <= b, the elliptic subsonic law above, and optionally a
    linear (laminar) branch from r_laminar to r = 1 that removes the infinite slope
    at r -> 1 (r_laminar = 0: off).
    """
    if r <= b:
        return 1.0
    if r >= 1.0:
        return 0.0
    if r_laminar > 0.0 and r > r_laminar:
        s = (r_laminar - b) / (1.0 - b)
        return math.sqrt(1.0 - s * s) * (1.0 - r) / (1.0 - r_laminar)
    s = (r - b) / (1.0 - b)
    return math.sqrt(1.0 - s * s)


@numba.njit(**INLINE)
def mass_flow(p_from, p_to, opening, p, base):
    """Signed mass flow [kg/s] through one valve path from port ``p_from`` to ``p_to``.

    ``m = rho_0 * opening * C * P_up * w(P_down / P_up)``, eqs. (11)-(14); it reverses
    when the pressures do (the higher one is upstream).
    """
    if opening <= 0.0:
        return 0.0
    scale = p[RHO0] * opening * p[base + C_SONIC]
    if p_from >= p_to:
        return scale * p_from * flow_function(p_to / p_from, p[base + B_CRIT], p[base + R_LAMINAR])
    return -scale * p_to * flow_function(p_from / p_to, p[base + B_CRIT], p[base + R_LAMINAR])


@numba.njit(**INLINE)
def chamber_flows(xr, p1, p2, p, base):
    """Mass flows into the cap and rod chambers [kg/s] for spool opening xr in [-1, 1]."""
    ps = p[base + P_SUPPLY]
    pe = p[base + P_EXHAUST]
    if xr >= 0.0:   # cap <- supply, rod -> exhaust
        return mass_flow(ps, p1, xr, p, base), -mass_flow(p2, pe, xr, p, base)
    return -mass_flow(p1, pe, -xr, p, base), mass_flow(ps, p2, -xr, p, base)


@numba.njit(**INLINE)
def pressure_rates(x, v, p1, p2, m1, m2, p, base):
    """Chamber pressure rates [Pa/s], eqs. (7)-(10), every m taken as flow *into* its chamber."""
    a1 = p[base + A1]
    a2 = p[base + A2]
    v1 = a1 * (p[base + L0] + x)
    v2 = a2 * (p[base + L0] + p[base + STROKE] - x)
    rt = p[R_GAS] * p[T_GAS]
    return (p[KAPPA] / v1 * (rt * m1 - p1 * a1 * v),
            p[KAPPA] / v2 * (rt * m2 + p2 * a2 * v))


@numba.njit(**INLINE)
def pneumatic_force(p1, p2, p, base):
    """Piston force of the chambers [N], eqs. (2)-(3) without the friction terms.

    Includes the printed seal term ``-k_p (P_1 - P_2)`` (if chosen) and the
    atmospheric force on the rod cross-section (if chosen).
    """
    force = p[base + A1] * p1 - p[base + A2] * p2
    if p[ROD_ATM] > 0.5:
        force -= p[P_ATM] * (p[base + A1] - p[base + A2])
    if p[SEAL_DISSIPATIVE] < 0.5:
        force -= p[base + K_SEAL] * (p1 - p2)
    return force


@numba.njit(**JIT)
def spool_target(voltage, dead_zone):
    """Spool opening in [-1, 1] commanded by a coil voltage in [0, 10] V (5 V: closed).

    :param dead_zone: half-width d [V] of the valve's dead zone around 5 V, in [0, 5):
        closed for |u - 5| <= d, else ``sign(u - 5) (|u - 5| - d) / (5 - d)``.
    """
    e = voltage - 5.0
    if abs(e) <= dead_zone:
        return 0.0
    xr = (e - dead_zone) / (5.0 - dead_zone) if e > 0.0 else (e + dead_zone) / (5.0 - dead_zone)
    return min(1.0, max(-1.0, xr))


@numba.njit(**INLINE)
def mass_matrix(p):
    """The 2x2 mass matrix [kg] of the generalised coordinates (x_a, x_b): (m11, m12, m22).

    ``paper``: eqs. (5)-(6), two decoupled axes.  ``coupled``: Newton on the two
    moving bodies (A's piston with B's body, m1; B's piston with the load, m2, at
    x_a + x_b), kinetic energy m1 v_a^2 / 2 + m2 (v_a + v_b)^2 / 2, so each
    cylinder's force and friction act on its own coordinate.
    """
    m_a, m_b = p[AXIS_A + M_PISTON], p[AXIS_B + M_PISTON]
    if p[DYN_COUPLED] > 0.5:
        m1, m2 = m_a + p[M_BODY_B], m_b + p[M_LOAD]
        return m1 + m2, m2, m2
    return p[M_LOAD] + m_a + p[M_BODY_B] + m_b, 0.0, p[M_LOAD] + m_b


@numba.njit(**INLINE)
def axis_rates(x, v, p1, p2, xr, p, base):
    """Flows into both chambers, pressure rates and the pneumatic force of one axis."""
    m1, m2 = chamber_flows(xr, p1, p2, p, base)
    dp1, dp2 = pressure_rates(x, v, p1, p2, m1, m2, p, base)
    return m1, m2, dp1, dp2, pneumatic_force(p1, p2, p, base)
