"""The offline closed loop, compiled: splitter output, P law and plant, step by step.

The P law is ``pneu_control.logic.p_law_voltage`` itself, compiled here, so the
offline loop and the controller node compute the same commands to the bit.
"""
from __future__ import annotations

import numba
import numpy as np

from pneu_control.logic import p_law_voltage

from .integrator import N_SAVED, period_step
from .layout import INLINE, JIT, STATE_AXIS, X

_p_law = numba.njit(**INLINE)(p_law_voltage)

@numba.njit(**JIT)
def run_closed_loop(state, params, gains, before, after, step_index, n_steps, period, n_sub,
                    n_rest, states, commands, setpoints, mass_in, work):
    """Run every set's closed loop for ``n_steps`` control periods, recording each instant.

    :param state: (N, 10) initial states, advanced in place.
    :param params: (N, N_PARAMS) packed parameters.
    :param gains: (N,) P gains [V/m].
    :param before: (N, 2) setpoints of A and B [m] before the step.
    :param after: (N, 2) setpoints of A and B [m] from control instant ``step_index`` on.
    :param n_sub: substeps per period while anything moves.
    :param n_rest: substeps per period while both pistons rest (:func:`.integrator.period_step`).
    :param states: (n_steps+1, N, 10) output: the state at each control instant.
    :param commands: (n_steps+1, N, 2) output: the valve voltages [V] from each instant.
    :param setpoints: (n_steps+1, N, 2) output: the setpoints in force at each instant.
    :param mass_in: (N, 4) accumulated chamber masses [kg], updated.
    :param work: (N, 2) accumulated friction work of axes a and b [J], updated.
    """
    u = commands[0, 0].copy()
    saved = np.empty(N_SAVED)   # scratch of period_step, allocated once
    for i in range(state.shape[0]):
        s = state[i]
        for step in range(n_steps + 1):
            target = after[i] if step >= step_index else before[i]
            states[step, i] = s
            u[0] = _p_law(gains[i], target[0], s[X])
            u[1] = _p_law(gains[i], target[1], s[STATE_AXIS + X])
            commands[step, i] = u
            setpoints[step, i] = target
            if step < n_steps:
                period_step(s, params[i], u, period, n_sub, n_rest, mass_in[i], work[i],
                            saved)
