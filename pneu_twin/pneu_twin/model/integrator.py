"""The fixed-step integrator of the model, compiled with numba: one control period
of one parameter set (:func:`period_step`) or of many (:func:`advance`).

Substeps of a second-order IMEX scheme (see :func:`_substep`), short ones while
anything moves, long ones while both pistons rest.  The spool follows its first-order
lag exactly; mass flows and pressure rates are explicit (Heun, the equations of
:mod:`.kernel`); the velocities are implicit in the friction, which is set-valued at
rest (exact static friction, :mod:`.stick_slip`); the end stops are inelastic: a
piston that would leave its stroke stops at the end.  Layout of the vectors:
:mod:`.layout`.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .kernel import axis_rates, mass_matrix, pneumatic_force, spool_target
from .layout import (AXIS_A, AXIS_B, DEAD_ZONE, F_VISC, JIT, N_STATE, P1, P2, P_EXHAUST,
                     STATE_AXIS, STROKE, TAU_SPOOL, V, X, XR)
from .stick_slip import friction_level, move, solve_piece

CORRECTOR_PASSES = 2
N_SAVED = N_STATE + 4 + 2   # state, chamber masses, friction work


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
    ma10, ma20, dpa10, dpa20, fpa0 = axis_rates(xa0, va0, pa10, pa20, xra0, p, AXIS_A)
    mb10, mb20, dpb10, dpb20, fpb0 = axis_rates(xb0, vb0, pb10, pb20, xrb0, p, AXIS_B)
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
        ma11, ma21, dpa11, dpa21, fpa1 = axis_rates(xa1, va1, pa11, pa21, xra1, p, AXIS_A)
        mb11, mb21, dpb11, dpb21, fpb1 = axis_rates(xb1, vb1, pb11, pb21, xrb1, p, AXIS_B)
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
def period_step(state, p, u, period, n_sub, n_rest, mass_in, work, saved):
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
    :param saved: (N_SAVED,) scratch for the start of a tried rest period, allocated
        once by the caller (copies made here cost three heap allocations per rest period).
    """
    if n_rest > 0 and state[V] == 0.0 and state[STATE_AXIS + V] == 0.0:
        saved[:N_STATE] = state
        saved[N_STATE:N_STATE + 4] = mass_in
        saved[N_STATE + 4:] = work
        held = True
        for _ in range(n_rest):
            _substep(state, p, u, period / n_rest, mass_in, work)
            if state[V] != 0.0 or state[STATE_AXIS + V] != 0.0:
                held = False
                break
        if held and _holds(state, p):
            return
        state[:] = saved[:N_STATE]
        mass_in[:] = saved[N_STATE:N_STATE + 4]
        work[:] = saved[N_STATE + 4:]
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
    saved = np.empty(N_SAVED)
    for i in range(states.shape[0]):
        period_step(states[i], params[i], commands[i], period, n_sub, n_rest, mass_in[i],
                    work[i], saved)
