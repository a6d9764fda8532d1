"""Exact (set-valued) stick/slip friction, resolved inside the implicit velocity step.

Friction of each cylinder, eqs. (15)-(16) with the sign taken as a set:

    F_f = f v + L(v) Sign(v),   L(v) = F_c + F_br exp(-(v/v_s)^2) [+ k_p |P_1 - P_2|]

``Sign(0)`` is the whole interval [-1, 1]: a piston at rest stays exactly at rest
while the net applied force is within the static friction L(0), and starts when it
exceeds it (Karnopp's law, without his velocity band).  Nothing is regularised, so
no numerical friction parameter exists.

The velocity update over a piece of length tau, with the applied (pneumatic) forces
F held, the viscous term trapezoidal and the level L taken at the piece's velocity
estimate, is for the two generalised velocities v = (v_a, v_b)

    (M + tau/2 D) v_e = M v_s + tau (F - D v_s / 2) - lambda,
    lambda_k in tau L_k Sign(v_e,k)   (a one-sided set on an end stop),

where M is the 2x2 mass matrix (diagonal for the paper's decoupled eqs. (5)-(6),
full for Newton on the two bodies).  This is a small complementarity problem with
exactly one solution (it is the optimality condition of a strongly convex
function); :func:`solve_piece` finds it by trying the nine stick / slide+ /
slide- combinations and taking the consistent one.

Reversals: :func:`move` keeps a sliding axis on its sign and, when its velocity
would cross zero inside the piece, cuts the piece at the crossing, sets that axis
to rest, and solves the rest of the piece from there (it then sticks or slips as
the force says).  So the friction never pushes a piston the way it moves.
"""
from __future__ import annotations

import math

import numba

from .layout import F_BREAK, F_COUL, INLINE, JIT, K_SEAL, SEAL_DISSIPATIVE, V_STRIBECK

MAX_PIECES = 4   # a piece ends when an axis comes to rest: two axes, plus a spare
_INF = math.inf
# stick first: a piston that can stay at rest does (exact zero velocity and position)
_ORDER_A = (0, 0, 0, 1, -1, 1, 1, -1, -1)
_ORDER_B = (0, 1, -1, 0, 0, 1, -1, 1, -1)


@numba.njit(**INLINE)
def friction_level(v, p1, p2, p, base):
    """Velocity-dependent friction magnitude L(v) [N]: Coulomb, Stribeck peak, dissipative seal.

    :param v: relative piston velocity [m/s] (L(0) is the static friction).
    :param p1: cap-side pressure [Pa abs] (seal term only).
    :param p2: rod-side pressure [Pa abs] (seal term only).
    """
    level = p[base + F_COUL] + p[base + F_BREAK]
    if v != 0.0:   # at rest (most of a stick-slip run) the exponential is 1
        ratio = v / p[base + V_STRIBECK]
        level -= p[base + F_BREAK] * (1.0 - math.exp(-ratio * ratio))
    if p[SEAL_DISSIPATIVE] > 0.5:
        level += p[base + K_SEAL] * abs(p1 - p2)
    return level


@numba.njit(**JIT)
def _allowed(sigma, fixed, side):
    """Whether mode sigma (0 stick, +-1 slide) is a candidate for one axis.

    A sliding axis (fixed = its sign) keeps its sign; an axis at rest may stick or
    slide either way, except into an end stop it rests on (side -1: the 0 stop,
    +1: the full-stroke stop).
    """
    if fixed != 0:
        return sigma == fixed
    return sigma == 0 or sigma != side


@numba.njit(**JIT)
def _stick_violation(lam, bound, side):
    """How far a sticking axis's friction impulse lies outside its static cone [N s].

    On an end stop the stop takes any push into it, so that side is unbounded.
    """
    lo = -_INF if side < 0 else -bound
    hi = _INF if side > 0 else bound
    if lam > hi:
        return lam - hi
    if lam < lo:
        return lo - lam
    return 0.0


@numba.njit(**JIT)
def _solve_axis(w, q, j, fixed, side):
    """``w v = q - lambda``, ``lambda in j Sign(v)`` for one axis: (v [m/s], lambda [N s])."""
    if fixed == 0:
        if _stick_violation(q, j, side) == 0.0:
            return 0.0, q
        sigma = 1.0 if q > 0.0 else -1.0
    else:
        sigma = 1.0 if fixed > 0 else -1.0
    return (q - j * sigma) / w, j * sigma


@numba.njit(**JIT)
def solve_piece(w11, w12, w22, qa, qb, ja, jb, fixed_a, fixed_b, side_a, side_b):
    """Solve ``W v = q - lambda`` with ``lambda_k in j_k Sign(v_k)`` for both axes.

    :param w11: iteration matrix W = M + tau/2 D [kg], symmetric positive definite.
    :param w12: its off-diagonal entry [kg] (0 for decoupled axes).
    :param w22: its second diagonal entry [kg].
    :param qa: right-hand side of axis a [N s] (momentum plus applied impulse).
    :param qb: right-hand side of axis b [N s].
    :param ja: friction impulse bound tau L_a [N s] (>= 0).
    :param jb: friction impulse bound tau L_b [N s].
    :param fixed_a: sign of a sliding axis a (it stays sliding that way), 0 at rest.
    :param fixed_b: the same for axis b.
    :param side_a: -1 / +1 when axis a rests on its 0 / full-stroke stop, else 0.
    :param side_b: the same for axis b.
    :returns: end velocities (va, vb) [m/s] and friction impulses (lambda_a, lambda_b) [N s].
    """
    if w12 == 0.0:   # decoupled axes (eqs. 5-6): one scalar problem each
        va, lam_a = _solve_axis(w11, qa, ja, fixed_a, side_a)
        vb, lam_b = _solve_axis(w22, qb, jb, fixed_b, side_b)
        return va, vb, lam_a, lam_b
    best = _INF
    ra = rb = la = lb = 0.0
    for i in range(9):
        sa, sb = _ORDER_A[i], _ORDER_B[i]
        if not (_allowed(sa, fixed_a, side_a) and _allowed(sb, fixed_b, side_b)):
            continue
        if sa == 0 and sb == 0:
            va = vb = 0.0
            lam_a, lam_b = qa, qb
        elif sa == 0:
            lam_b = jb * sb
            vb = (qb - lam_b) / w22
            va = 0.0
            lam_a = qa - w12 * vb
        elif sb == 0:
            lam_a = ja * sa
            va = (qa - lam_a) / w11
            vb = 0.0
            lam_b = qb - w12 * va
        else:
            lam_a, lam_b = ja * sa, jb * sb
            det = w11 * w22 - w12 * w12
            va = ((qa - lam_a) * w22 - w12 * (qb - lam_b)) / det
            vb = (w11 * (qb - lam_b) - w12 * (qa - lam_a)) / det
        violation = 0.0
        if sa == 0:
            violation += _stick_violation(lam_a, ja, side_a)
        elif fixed_a == 0:
            violation += max(0.0, -sa * va * w11)
        if sb == 0:
            violation += _stick_violation(lam_b, jb, side_b)
        elif fixed_b == 0:
            violation += max(0.0, -sb * vb * w22)
        if violation < best:   # exactly one combination is consistent; round-off may
            best = violation    # leave none exactly so, then the nearest one is taken
            ra, rb, la, lb = va, vb, lam_a, lam_b
            if violation == 0.0:
                break
    return ra, rb, la, lb


@numba.njit(**JIT)
def _sign(v):
    return 1 if v > 0.0 else (-1 if v < 0.0 else 0)


@numba.njit(**JIT)
def _piece(m11, m12, m22, da, db, va, vb, fa, fb, la, lb, fixed_a, fixed_b, side_a, side_b, tau):
    """One piece of the velocity update (see the module docstring) of length tau [s]."""
    w11, w22 = m11 + 0.5 * tau * da, m22 + 0.5 * tau * db
    qa = m11 * va + m12 * vb + tau * (fa - 0.5 * da * va)
    qb = m12 * va + m22 * vb + tau * (fb - 0.5 * db * vb)
    return solve_piece(w11, m12, w22, qa, qb, tau * la, tau * lb, fixed_a, fixed_b,
                       side_a, side_b)


@numba.njit(**JIT)
def move(m11, m12, m22, da, db, va, vb, fa, fb, la, lb, side_a, side_b, h):
    """Velocities after h [s] under held forces, stopping exactly where a velocity reaches 0.

    :param m11: mass matrix entry [kg] (``m12`` off-diagonal, ``m22`` second diagonal).
    :param da: viscous coefficient f of axis a [N s/m] (``db`` of b).
    :param va: velocity of axis a at the start [m/s] (``vb`` of b).
    :param fa: applied (pneumatic) generalised force on axis a [N] (``fb`` on b).
    :param la: friction level L_a [N] over the step (``lb`` of b); L(0) where at rest.
    :param side_a: end stop axis a rests on (-1, 0, +1) at the start (``side_b``).
    :param h: step length [s].
    :returns: (va, vb) at the end [m/s], displacements (dxa, dxb) [m] (trapezoidal in
        each piece), friction work (wa, wb) [J] done *by the piston on* the friction
        (never negative).
    """
    dxa = dxb = wa = wb = 0.0
    left = h
    for piece in range(MAX_PIECES):
        # the last piece drops the sign constraint: a plain implicit step, consistent
        fixed_a = 0 if piece == MAX_PIECES - 1 else _sign(va)
        fixed_b = 0 if piece == MAX_PIECES - 1 else _sign(vb)
        ea, eb, lam_a, lam_b = _piece(m11, m12, m22, da, db, va, vb, fa, fb, la, lb,
                                      fixed_a, fixed_b, side_a, side_b, left)
        theta_a = va / (va - ea) if fixed_a * ea < 0.0 else 1.0
        theta_b = vb / (vb - eb) if fixed_b * eb < 0.0 else 1.0
        theta = min(theta_a, theta_b)
        tau = left
        if theta < 1.0:   # an axis would reverse: stop it where its velocity is zero
            tau = theta * left
            ea, eb, lam_a, lam_b = _piece(m11, m12, m22, da, db, va, vb, fa, fb, la, lb,
                                          fixed_a, fixed_b, side_a, side_b, tau)
            if theta_a <= theta or fixed_a * ea < 0.0:
                ea = 0.0
            if theta_b <= theta or fixed_b * eb < 0.0:
                eb = 0.0
        mean_a, mean_b = 0.5 * (va + ea), 0.5 * (vb + eb)
        dxa += tau * mean_a
        dxb += tau * mean_b
        wa += lam_a * mean_a + tau * da * mean_a * mean_a
        wb += lam_b * mean_b + tau * db * mean_b * mean_b
        va, vb = ea, eb
        left -= tau
        if theta >= 1.0 or left <= 0.0:
            break
    return va, vb, dxa, dxb, wa, wb
