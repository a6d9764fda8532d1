"""Index layout of the kernel's flat parameter and state vectors.

Parameters of one set are a flat float64 vector (built by
:func:`pneu_twin.model.packing.pack`); the state of one set is

    [x_a, v_a, P_a1, P_a2, xr_a,  x_b, v_b, P_b1, P_b2, xr_b]

positions [m] and velocities [m/s] of each piston relative to its own body,
chamber pressures [Pa abs] (1 = cap side, 2 = rod side), spool openings xr in
[-1, 1] (positive: cap side to supply).
"""
from __future__ import annotations

# --- parameter vector layout -----------------------------------------------------------
# per-axis block (offset AXIS_A or AXIS_B)
A1, A2, STROKE, L0, M_PISTON, P_SUPPLY, P_EXHAUST, C_SONIC, B_CRIT, R_LAMINAR, TAU_SPOOL, \
    F_VISC, F_COUL, F_BREAK, V_STRIBECK, K_SEAL, DEAD_ZONE = range(17)
AXIS_SIZE = 17
AXIS_A = 0
AXIS_B = AXIS_SIZE
# global block
_G = 2 * AXIS_SIZE
M_BODY_B, M_LOAD, KAPPA, R_GAS, T_GAS, RHO0, DYN_COUPLED, ROD_ATM, P_ATM, SEAL_DISSIPATIVE = \
    range(_G, _G + 10)
N_PARAMS = _G + 10

# --- state vector layout ---------------------------------------------------------------
X, V, P1, P2, XR = range(5)
STATE_AXIS = 5
N_STATE = 10

# fastmath turned 5 V into a 6e-17 opening, so IEEE arithmetic throughout.  error_model
# 'numpy' drops the zero-divisor test numba puts before every division ('python' raises
# ZeroDivisionError): the validated parameters keep every divisor of the model nonzero
# (volumes, 1 - b, 5 V - dead zone, v_s, det of the mass matrix), so the bits are the same.
JIT = dict(cache=True, fastmath=False, error_model='numpy')
# The small functions the substep calls many times are inlined into it at numba-IR
# level: a call that passes the parameter array costs a reference-count increment and
# decrement (two out-of-line atomic calls) besides the call, and LLVM did not inline
# them across the cached modules.  Same operations in the same order: the same bits.
INLINE = dict(JIT, inline='always')
