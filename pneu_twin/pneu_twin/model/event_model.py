"""The plant's equations per friction mode, for the event-driven reference
(:mod:`.event_reference`): forces, accelerations, events and the choice of modes at rest.

Each axis is either **stuck** (v = 0, x frozen; the friction is whatever force keeps
it there) or **sliding** one way (friction ``f v + L(v) sign``, with
``L(v) = F_c + F_br exp(-(v/v_s)^2) [+ k_p |P_1 - P_2|]``).  Shares none of the
stepper's friction code (:mod:`.stick_slip`); only the valve, flow and pressure
functions of :mod:`.kernel`.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from . import kernel as k
from .packing import pack
from .params import PlantParams

STUCK = 0
"""The mode of a stuck axis; a sliding axis's mode is its direction (+1 or -1)."""


@dataclass(frozen=True)
class _Axis:
    """Constants of one axis: offsets, stroke [m], friction coefficients [N, N s/m, m/s, m^2]."""

    base: int
    offset: int
    stroke: float
    viscous: float
    coulomb: float
    breakaway: float
    stribeck: float
    seal: float


def _axes(params: PlantParams) -> tuple[_Axis, _Axis]:
    out = []
    for base, offset, cyl in ((k.AXIS_A, 0, params.cylinder_a),
                              (k.AXIS_B, k.STATE_AXIS, params.cylinder_b)):
        fr = cyl.friction
        out.append(_Axis(base, offset, cyl.stroke_m, fr.viscous_n_s_m, fr.coulomb_n,
                         fr.breakaway_n, fr.stribeck_velocity_m_s, fr.seal_coefficient_m2))
    return out[0], out[1]


def _mass_matrix(params: PlantParams) -> np.ndarray:
    """Mass matrix [kg] of (x_a, x_b): eqs. (5)-(6), or Newton on the two bodies."""
    m_a, m_b = params.cylinder_a.piston_mass_kg, params.cylinder_b.piston_mass_kg
    if params.options.dynamics == 'coupled':
        m1, m2 = m_a + params.body_mass_b_kg, m_b + params.load_mass_kg
        return np.array([[m1 + m2, m2], [m2, m2]])
    return np.diag([params.load_mass_kg + m_a + params.body_mass_b_kg + m_b,
                    params.load_mass_kg + m_b])


@numba.njit(cache=True)
def _pneumatics(y, vec, u, rates, force):
    """Pressure and spool rates into ``rates`` and pneumatic forces into ``force`` [N].

    The valve, flow and pressure laws are the kernel's; mechanics and friction are not
    here (they are this module's own, in Python).
    """
    for i in range(2):
        base = k.AXIS_A if i == 0 else k.AXIS_B
        o = i * k.STATE_AXIS
        x, v, p1, p2 = y[o + k.X], y[o + k.V], y[o + k.P1], y[o + k.P2]
        tau = vec[base + k.TAU_SPOOL]
        target = k.spool_target(u[i], vec[base + k.DEAD_ZONE])
        xr = target if tau <= 0.0 else y[o + k.XR]
        m1, m2 = k.chamber_flows(xr, p1, p2, vec, base)
        rates[o + k.P1], rates[o + k.P2] = k.pressure_rates(x, v, p1, p2, m1, m2, vec, base)
        rates[o + k.XR] = 0.0 if tau <= 0.0 else (target - y[o + k.XR]) / tau
        force[i] = k.pneumatic_force(p1, p2, vec, base)


class EventModel:
    """The plant's equations per mode, their events, and the mode choice at rest.

    :param params: validated plant parameters.
    """

    def __init__(self, params: PlantParams) -> None:
        self.params = params
        self.vec = pack(params)
        self.axes = _axes(params)
        self.mass = _mass_matrix(params).tolist()
        self.dissipative_seal = params.options.seal_term == 'dissipative'
        self.valves = (params.cylinder_a.valve, params.cylinder_b.valve)
        self.u = np.full(2, 5.0)

    # --- forces ------------------------------------------------------------------------
    def level(self, axis: _Axis, v: float, p1: float, p2: float) -> float:
        """Friction magnitude L(v) [N] (L(0): static friction)."""
        level = axis.coulomb + axis.breakaway * math.exp(-(v / axis.stribeck) ** 2)
        if self.dissipative_seal:
            level += axis.seal * abs(p1 - p2)
        return level

    def pneumatics(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pneumatic forces [N] and the state rates of pressures and spools."""
        force = np.empty(2)
        rates = np.zeros(k.N_STATE)
        _pneumatics(y, self.vec, self.u, rates, force)
        return force, rates

    def mechanics(self, y: np.ndarray, modes: tuple[int, int], force: np.ndarray
                  ) -> tuple[tuple[float, float], tuple[float, float]]:
        """Accelerations [m/s^2] in the given modes, and the holding force [N] of stuck axes.

        Generalised forces ``Q_k = F_k - f v_k - L_k(v_k) sign_k`` on sliding axes;
        a stuck axis has a_k = 0 and takes the friction force ``r_k`` that holds it.
        """
        q = [float(force[0]), float(force[1])]
        for i, ax in enumerate(self.axes):
            if modes[i] != STUCK:
                o = ax.offset
                v = y[o + k.V]
                q[i] -= ax.viscous * v + modes[i] * self.level(ax, v, y[o + k.P1], y[o + k.P2])
        (m11, m12), (m21, m22) = self.mass
        acc0 = acc1 = 0.0
        if modes[0] != STUCK and modes[1] != STUCK:
            det = m11 * m22 - m12 * m21
            acc0 = (q[0] * m22 - m12 * q[1]) / det
            acc1 = (m11 * q[1] - m21 * q[0]) / det
        elif modes[0] != STUCK:
            acc0 = q[0] / m11
        elif modes[1] != STUCK:
            acc1 = q[1] / m22
        # the friction force each axis needs (that of a stuck axis holds it)
        hold = (force[0] - m11 * acc0 - m12 * acc1, force[1] - m21 * acc0 - m22 * acc1)
        return (acc0, acc1), hold

    def derivative(self, y: np.ndarray, modes: tuple[int, int]) -> np.ndarray:
        force, rates = self.pneumatics(y)
        acc, _ = self.mechanics(y, modes, force)
        for i, ax in enumerate(self.axes):
            if modes[i] != STUCK:
                rates[ax.offset + k.X] = y[ax.offset + k.V]
                rates[ax.offset + k.V] = acc[i]
        return rates

    # --- modes -------------------------------------------------------------------------
    def stop_side(self, y: np.ndarray, i: int) -> int:
        x = y[self.axes[i].offset + k.X]
        return -1 if x <= 0.0 else (1 if x >= self.axes[i].stroke else 0)

    def _holds(self, y: np.ndarray, i: int, hold: float) -> bool:
        ax = self.axes[i]
        static = self.level(ax, 0.0, y[ax.offset + k.P1], y[ax.offset + k.P2])
        side = self.stop_side(y, i)
        return (hold <= static or side > 0) and (hold >= -static or side < 0)

    def choose_modes(self, y: np.ndarray, modes: tuple[int, int],
                     must_leave: tuple[bool, bool] = (False, False)) -> tuple[int, int]:
        """Modes of the axes at rest (v = 0) given the sliding ones; stuck preferred.

        :param must_leave: axes whose holding force has just crossed static friction
            (an event), so they slide even where round-off would let them stick.
        """
        force, _ = self.pneumatics(y)
        options = []
        for i in range(2):
            if modes[i] != STUCK and y[self.axes[i].offset + k.V] != 0.0:
                options.append((modes[i],))
                continue
            side = self.stop_side(y, i)
            choice = [] if must_leave[i] else [STUCK]
            choice += [s for s in (1, -1) if s != side]
            options.append(tuple(choice))
        best, best_miss = None, math.inf
        for combo in itertools.product(*options):
            acc, hold = self.mechanics(y, combo, force)
            miss = 0.0
            for i in range(2):
                at_rest = y[self.axes[i].offset + k.V] == 0.0
                if combo[i] == STUCK:
                    miss += 0.0 if self._holds(y, i, hold[i]) else abs(hold[i])
                elif at_rest and combo[i] * acc[i] <= 0.0:
                    miss += abs(acc[i]) + 1e-300
            if miss == 0.0:
                return combo
            if miss < best_miss:
                best, best_miss = combo, miss
        return best

    # --- events ------------------------------------------------------------------------
    def events(self, y: np.ndarray, modes: tuple[int, int]
               ) -> list[tuple[int, str, Callable[[float, np.ndarray], float]]]:
        """Terminal event functions for the given modes at state y, each tagged (axis, kind)."""
        out = []
        for i, ax in enumerate(self.axes):
            o = ax.offset
            sigma = modes[i]
            if sigma != STUCK:
                def velocity_zero(_t, y, o=o):
                    return y[o + k.V]
                velocity_zero.direction = -sigma
                out.append((i, 'stop', velocity_zero))
                if sigma < 0:
                    def at_zero(_t, y, o=o):
                        return y[o + k.X]
                    at_zero.direction = -1
                    out.append((i, 'end', at_zero))
                else:
                    def at_stroke(_t, y, o=o, stroke=ax.stroke):
                        return y[o + k.X] - stroke
                    at_stroke.direction = 1
                    out.append((i, 'end', at_stroke))
            else:
                for sign in (s for s in (1, -1) if s != self.stop_side(y, i)):
                    def breaks(_t, y, i=i, o=o, sign=sign, ax=ax):
                        force, _ = self.pneumatics(y)
                        _, hold = self.mechanics(y, modes, force)
                        return sign * hold[i] - self.level(ax, 0.0, y[o + k.P1], y[o + k.P2])
                    breaks.direction = 1
                    out.append((i, f'break{sign:+d}', breaks))
        for _, _, fn in out:
            fn.terminal = True
        return out
