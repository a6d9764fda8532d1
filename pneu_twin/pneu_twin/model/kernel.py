"""The model equations (1)-(16) and the fixed-step integrator, compiled with numba.

Why numba: the plant node advances the model by one 1 ms control period per
message round, and the studies run hundreds of 5 s responses; an interpreted
right-hand side costs tens of microseconds per evaluation, which would make the
twin slower than the rig it stands for.  The same compiled functions serve the
plant node, the offline closed loop and the batch studies, so they all integrate
one model; the event-driven reference (:mod:`.event_reference`) shares the valve,
flow and pressure functions below but not the friction.

Layout of the parameter and state vectors: :mod:`.layout` (re-exported here).
Commands are coil voltages [V], 0-10 V, 5 V centred; they are validated before
they reach this module.

Integrator (:func:`advance`, :func:`period_step`): substeps of a second-order IMEX
scheme (see :func:`_substep`), short ones while anything moves, long ones while
both pistons rest.  The spool follows its first-order lag exactly; mass flows and
pressure rates are explicit (Heun); the velocities are implicit in the friction,
which is set-valued at rest (exact static friction, :mod:`.stick_slip`); the end
stops are inelastic: a piston that would leave its stroke stops at the end.
"""
from __future__ import annotations

import math

import numba

from .layout import *  # noqa: F401,F403  (kernel.X, kernel.N_PARAMS, ... for callers)
from .layout import (A1, A2, AXIS_A, AXIS_B, B_CRIT, C_SONIC, DEAD_ZONE, DYN_COUPLED, F_VISC,
                     JIT, KAPPA, K_SEAL, L0, M_BODY_B, M_LOAD, M_PISTON, P1, P2, P_ATM,
                     P_EXHAUST, P_SUPPLY, R_GAS, R_LAMINAR, RHO0, ROD_ATM, SEAL_DISSIPATIVE,
                     STATE_AXIS, STROKE, T_GAS, TAU_SPOOL, V, X, XR)
from .stick_slip import friction_level, move, solve_piece

CORRECTOR_PASSES = 2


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


@numba.njit(**JIT)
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


@numba.njit(**JIT)
def chamber_flows(xr, p1, p2, p, base):
    """Mass flows into the cap and rod chambers [kg/s] for spool opening xr in [-1, 1]."""
    ps = p[base + P_SUPPLY]
    pe = p[base + P_EXHAUST]
    if xr >= 0.0:   # cap <- supply, rod -> exhaust
        return mass_flow(ps, p1, xr, p, base), -mass_flow(p2, pe, xr, p, base)
    return -mass_flow(p1, pe, -xr, p, base), mass_flow(ps, p2, -xr, p, base)


@numba.njit(**JIT)
def pressure_rates(x, v, p1, p2, m1, m2, p, base):
    """Chamber pressure rates [Pa/s], eqs. (7)-(10), every m taken as flow *into* its chamber."""
    a1 = p[base + A1]
    a2 = p[base + A2]
    v1 = a1 * (p[base + L0] + x)
    v2 = a2 * (p[base + L0] + p[base + STROKE] - x)
    rt = p[R_GAS] * p[T_GAS]
    return (p[KAPPA] / v1 * (rt * m1 - p1 * a1 * v),
            p[KAPPA] / v2 * (rt * m2 + p2 * a2 * v))


@numba.njit(**JIT)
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


@numba.njit(**JIT)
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


@numba.njit(**JIT)
def _axis_rates(x, v, p1, p2, xr, p, base):
    """Flows into both chambers, pressure rates and the pneumatic force of one axis."""
    m1, m2 = chamber_flows(xr, p1, p2, p, base)
    dp1, dp2 = pressure_rates(x, v, p1, p2, m1, m2, p, base)
    return m1, m2, dp1, dp2, pneumatic_force(p1, p2, p, base)


@numba.njit(**JIT)
def _stop_side(x, stroke):
    """-1 on the retracted stop, +1 on the extended stop, 0 in between."""
    if x <= 0.0:
        return -1
    if x >= stroke:
        return 1
    return 0


@numba.njit(**JIT)
def _end_stops(x, v, stroke):
    """Inelastic end stops: a piston that would leave [0, stroke] rests on the stop."""
    if x <= 0.0 and v <= 0.0:
        return 0.0, 0.0
    if x >= stroke and v >= 0.0:
        return stroke, 0.0
    return x, v


@numba.njit(**JIT)
def _spool_end(xr0, voltage, dead_zone, tau, h):
    """Spool opening after h [s]: its first-order lag solved exactly (tau = 0: at once)."""
    target = spool_target(voltage, dead_zone)
    if tau <= 0.0:
        return target
    return target + (xr0 - target) * math.exp(-h / tau)


@numba.njit(**JIT)
def _substep(state, p, u, h, mass_in, work):
    """One substep of length h [s] for one parameter set: IMEX Heun / trapezoidal.

    Predictor: explicit Euler for flows and pressures, the velocity step of
    :func:`stick_slip.move` under the forces at the start.  Corrector (twice, each
    pass at the previous pass's end state): trapezoidal average of the pneumatic
    forces and pressure rates of start and end, the friction level at the mean
    velocity, the same exact velocity step.  Second order where the motion is
    smooth; the second pass brings the scheme close to the implicit trapezoid, whose
    smaller error constant matters where the Stribeck drop after break-away
    amplifies differences.  A piston at rest whose mean applied force is within its
    static friction ends the substep exactly where it began.
    """
    sa, sb = 0, STATE_AXIS
    xa0, va0, pa10, pa20 = state[sa + X], state[sa + V], state[sa + P1], state[sa + P2]
    xb0, vb0, pb10, pb20 = state[sb + X], state[sb + V], state[sb + P1], state[sb + P2]
    stroke_a, stroke_b = p[AXIS_A + STROKE], p[AXIS_B + STROKE]
    # spool lag, exact over the substep; stage 1 uses the start, stage 2 the end value
    tau_a, tau_b = p[AXIS_A + TAU_SPOOL], p[AXIS_B + TAU_SPOOL]
    xra1 = _spool_end(state[sa + XR], u[0], p[AXIS_A + DEAD_ZONE], tau_a, h)
    xrb1 = _spool_end(state[sb + XR], u[1], p[AXIS_B + DEAD_ZONE], tau_b, h)
    xra0 = xra1 if tau_a <= 0.0 else state[sa + XR]
    xrb0 = xrb1 if tau_b <= 0.0 else state[sb + XR]
    m11, m12, m22 = mass_matrix(p)
    da, db = p[AXIS_A + F_VISC], p[AXIS_B + F_VISC]
    side_a, side_b = _stop_side(xa0, stroke_a), _stop_side(xb0, stroke_b)

    # stage 1 at the start of the substep
    ma10, ma20, dpa10, dpa20, fpa0 = _axis_rates(xa0, va0, pa10, pa20, xra0, p, AXIS_A)
    mb10, mb20, dpb10, dpb20, fpb0 = _axis_rates(xb0, vb0, pb10, pb20, xrb0, p, AXIS_B)
    la = friction_level(va0, pa10, pa20, p, AXIS_A)
    lb = friction_level(vb0, pb10, pb20, p, AXIS_B)
    va1, vb1, dxa, dxb, _, _ = move(m11, m12, m22, da, db, va0, vb0, fpa0, fpb0, la, lb,
                                    side_a, side_b, h)
    xa1, va1 = _end_stops(xa0 + dxa, va1, stroke_a)
    xb1, vb1 = _end_stops(xb0 + dxb, vb1, stroke_b)
    floor_a = 1e-6 * p[AXIS_A + P_EXHAUST]
    floor_b = 1e-6 * p[AXIS_B + P_EXHAUST]
    pa11 = max(pa10 + h * dpa10, floor_a)
    pa21 = max(pa20 + h * dpa20, floor_a)
    pb11 = max(pb10 + h * dpb10, floor_b)
    pb21 = max(pb20 + h * dpb20, floor_b)

    # corrector passes: rates at the latest estimate of the end of the substep, then
    # the trapezoid
    half = 0.5 * h
    for _ in range(CORRECTOR_PASSES):
        ma11, ma21, dpa11, dpa21, fpa1 = _axis_rates(xa1, va1, pa11, pa21, xra1, p, AXIS_A)
        mb11, mb21, dpb11, dpb21, fpb1 = _axis_rates(xb1, vb1, pb11, pb21, xrb1, p, AXIS_B)
        la = friction_level(0.5 * (va0 + va1), 0.5 * (pa10 + pa11), 0.5 * (pa20 + pa21), p, AXIS_A)
        lb = friction_level(0.5 * (vb0 + vb1), 0.5 * (pb10 + pb11), 0.5 * (pb20 + pb21), p, AXIS_B)
        va1, vb1, dxa, dxb, wa, wb = move(m11, m12, m22, da, db, va0, vb0, 0.5 * (fpa0 + fpa1),
                                          0.5 * (fpb0 + fpb1), la, lb, side_a, side_b, h)
        xa1, va1 = _end_stops(xa0 + dxa, va1, stroke_a)
        xb1, vb1 = _end_stops(xb0 + dxb, vb1, stroke_b)
        pa11 = max(pa10 + half * (dpa10 + dpa11), floor_a)
        pa21 = max(pa20 + half * (dpa20 + dpa21), floor_a)
        pb11 = max(pb10 + half * (dpb10 + dpb11), floor_b)
        pb21 = max(pb20 + half * (dpb20 + dpb21), floor_b)

    state[sa + X], state[sa + V], state[sa + XR] = xa1, va1, xra1
    state[sb + X], state[sb + V], state[sb + XR] = xb1, vb1, xrb1
    # a positive floor only guards round-off; the flow law keeps P near [P_e, P_s]
    state[sa + P1], state[sa + P2] = pa11, pa21
    state[sb + P1], state[sb + P2] = pb11, pb21
    mass_in[0] += half * (ma10 + ma11)
    mass_in[1] += half * (ma20 + ma21)
    mass_in[2] += half * (mb10 + mb11)
    mass_in[3] += half * (mb20 + mb21)
    work[0] += wa
    work[1] += wb


@numba.njit(**JIT)
def _holds(state, p):
    """Whether static friction (and the end stops) hold both pistons at rest under the
    present pneumatic forces (the stick test of :func:`stick_slip.solve_piece`)."""
    sa, sb = 0, STATE_AXIS
    fa = pneumatic_force(state[sa + P1], state[sa + P2], p, AXIS_A)
    fb = pneumatic_force(state[sb + P1], state[sb + P2], p, AXIS_B)
    la = friction_level(0.0, state[sa + P1], state[sa + P2], p, AXIS_A)
    lb = friction_level(0.0, state[sb + P1], state[sb + P2], p, AXIS_B)
    m11, m12, m22 = mass_matrix(p)
    side_a = _stop_side(state[sa + X], p[AXIS_A + STROKE])
    side_b = _stop_side(state[sb + X], p[AXIS_B + STROKE])
    va, vb, _, _ = solve_piece(m11, m12, m22, fa, fb, la, lb, 0, 0, side_a, side_b)
    return va == 0.0 and vb == 0.0


@numba.njit(**JIT)
def period_step(state, p, u, period, n_sub, n_rest, mass_in, work):
    """Advance one set by one control period under constant commands.

    Substeps of ``period / n_sub``.  A period that starts with both pistons at rest
    is first tried in ``n_rest`` longer substeps: when both stay exactly at rest
    throughout and static friction still holds them at its end, that is the result
    (only the chamber pressures moved, and they are smooth); otherwise the period is
    done again from its start in the short substeps, so every start of motion is
    resolved by them.  Deterministic: the same inputs give the same bits.

    :param state: (10,) state, updated in place.
    :param p: packed parameters.
    :param u: (2,) coil voltages [V].
    :param period: control period [s].
    :param n_sub: substeps per period while anything moves.
    :param n_rest: substeps per period while both pistons rest (0: never try).
    :param mass_in: (4,) accumulated chamber masses [kg], updated.
    :param work: (2,) accumulated friction work [J], updated.
    """
    if n_rest > 0 and state[V] == 0.0 and state[STATE_AXIS + V] == 0.0:
        saved, saved_mass, saved_work = state.copy(), mass_in.copy(), work.copy()
        held = True
        for _ in range(n_rest):
            _substep(state, p, u, period / n_rest, mass_in, work)
            if state[V] != 0.0 or state[STATE_AXIS + V] != 0.0:
                held = False
                break
        if held and _holds(state, p):
            return
        state[:] = saved
        mass_in[:] = saved_mass
        work[:] = saved_work
    h = period / n_sub
    for _ in range(n_sub):
        _substep(state, p, u, h, mass_in, work)


@numba.njit(**JIT)
def advance(states, params, commands, period, n_sub, n_rest, mass_in, work):
    """Advance every set by one control period under constant commands (zero-order hold).

    :param states: (N, 10) states, updated in place.
    :param params: (N, N_PARAMS) packed parameters.
    :param commands: (N, 2) coil voltages [V] of valves A and B.
    :param period: control period [s].
    :param n_sub: substeps per period while anything moves (substep = period / n_sub).
    :param n_rest: substeps per period while both pistons rest (:func:`period_step`).
    :param mass_in: (N, 4) accumulated mass into chambers a1, a2, b1, b2 [kg], updated.
    :param work: (N, 2) accumulated friction work of axes a and b [J] (>= 0), updated.
    """
    for i in range(states.shape[0]):
        period_step(states[i], params[i], commands[i], period, n_sub, n_rest, mass_in[i],
                    work[i])
