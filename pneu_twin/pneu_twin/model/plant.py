"""The plant: both cylinders advanced one control period at a time.

This is what the plant node wraps: it holds the state, takes the two valve
commands, and returns the transducer readings.  Commands are validated here, so
a NaN or out-of-range voltage never reaches the kernel.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pneu_control.contract import CONTROL_PERIOD_S

from .integrator import advance
from .layout import P1, P2, STATE_AXIS, V, X
from .packing import initial_state, pack
from .params import PlantParams

DEFAULT_PERIOD_S = CONTROL_PERIOD_S   # the contract's control period [s]
# Halving both moves the paper step's response < 0.05 mm (tests/test_model_numerics.py;
# measured 0.006 mm at the end of issue 10's work, 0.03 mm on the stick-slip staircase
# of paper-as-read).  Exact friction has no stiff damper, so the substep is set by
# accuracy alone: 0.1 ms cost 2.5x the time for 0.005 mm.
DEFAULT_SUBSTEP_S = 2.5e-4      # while anything moves
# While both pistons rest (integrator.period_step): 1 ms would do for the smooth fill, but
# the explicit pressures then chatter by +-40 Pa where a chamber sits at its port
# pressure (0.5 ms: none measurable), for 5 % of the factorial's time.
DEFAULT_REST_SUBSTEP_S = 5e-4


class CommandError(ValueError):
    """A valve command outside 0-10 V or not finite."""


@dataclass(frozen=True)
class AxisReading:
    """What one cylinder's transducers report.

    :param position_m: piston position [m].
    :param velocity_m_s: piston velocity [m/s].
    :param pressure_cap_pa: cap-side pressure [Pa abs].
    :param pressure_rod_pa: rod-side pressure [Pa abs].
    """

    position_m: float
    velocity_m_s: float
    pressure_cap_pa: float
    pressure_rod_pa: float


@dataclass(frozen=True)
class PlantReading:
    """Both cylinders at plant time ``t_s`` [s]."""

    t_s: float
    a: AxisReading
    b: AxisReading


def check_voltage(name: str, voltage: float) -> float:
    """Return the voltage as float, or raise :class:`CommandError` naming the field."""
    value = float(voltage)
    if not (math.isfinite(value) and 0.0 <= value <= 10.0):
        raise CommandError(f'{name} = {voltage!r} V is outside the allowed range [0, 10] V')
    return value


def substeps_per_period(period_s: float, substep_s: float) -> int:
    """Whole number of substeps no longer than ``substep_s`` in one ``period_s``."""
    if not (math.isfinite(period_s) and 0.0 < period_s <= 1.0):
        raise ValueError(f'control period = {period_s!r} s is outside the allowed range (0, 1] s')
    if not (math.isfinite(substep_s) and 0.0 < substep_s):
        raise ValueError(f'substep = {substep_s!r} s must be a positive number of seconds')
    return max(1, math.ceil(period_s / substep_s - 1e-9))


class Plant:
    """Both cylinders of the manipulator, stepped by whole control periods.

    :param params: validated plant parameters.
    :param period_s: control period [s] (the plant node's step), in (0, 1].
    :param substep_s: longest integrator substep [s] while anything moves.
    :param rest_substep_s: longest substep [s] while both pistons rest.
    """

    def __init__(self, params: PlantParams, period_s: float = DEFAULT_PERIOD_S,
                 substep_s: float = DEFAULT_SUBSTEP_S,
                 rest_substep_s: float = DEFAULT_REST_SUBSTEP_S) -> None:
        self.params = params
        self.period_s = float(period_s)
        self.n_sub = substeps_per_period(period_s, substep_s)
        self.n_rest = substeps_per_period(period_s, rest_substep_s)
        self._p = pack(params)[None, :]
        self._u = np.full((1, 2), 5.0)
        self.reset()

    def reset(self) -> None:
        """Back to the initial state at t = 0."""
        self._state = initial_state(self.params)[None, :]
        # the state vector itself, read-only, for the plant node's per-step read (no copy:
        # read it, e.g. ``tolist``, before the next step overwrites it)
        self.state_row = self._state[0]
        self.state_row.flags.writeable = False
        self.mass_in_kg = np.zeros((1, 4))
        self.friction_work_j = np.zeros((1, 2))
        self.steps = 0

    @property
    def t_s(self) -> float:
        """Plant time [s]: whole periods since reset (no accumulated round-off)."""
        return self.steps * self.period_s

    @property
    def state_vector(self) -> np.ndarray:
        """A copy of the state vector (layout in :mod:`pneu_twin.model.layout`)."""
        return self._state[0].copy()

    def reading(self) -> PlantReading:
        s = self._state[0]
        axes = [AxisReading(float(s[o + X]), float(s[o + V]), float(s[o + P1]),
                            float(s[o + P2])) for o in (0, STATE_AXIS)]
        return PlantReading(self.t_s, axes[0], axes[1])

    def step(self, voltage_a_v: float, voltage_b_v: float) -> PlantReading:
        """Hold both commands for one period and advance; returns the new reading.

        :param voltage_a_v: valve A coil voltage [V], 0-10.
        :param voltage_b_v: valve B coil voltage [V], 0-10.
        :raises CommandError: for a NaN or out-of-range voltage (the state is unchanged).
        """
        self.advance_period(voltage_a_v, voltage_b_v)
        return self.reading()

    def advance_period(self, voltage_a_v: float, voltage_b_v: float) -> None:
        """:meth:`step` without building the reading (the plant node reads the state
        row itself: issue 12, 11 us a step); the same checks, a float within 0-10 V in
        one comparison (NaN, anything else, takes :func:`check_voltage`)."""
        u = self._u
        u[0, 0] = voltage_a_v if type(voltage_a_v) is float and 0.0 <= voltage_a_v <= 10.0 \
            else check_voltage('voltage_a', voltage_a_v)
        u[0, 1] = voltage_b_v if type(voltage_b_v) is float and 0.0 <= voltage_b_v <= 10.0 \
            else check_voltage('voltage_b', voltage_b_v)
        advance(self._state, self._p, u, self.period_s, self.n_sub, self.n_rest,
                self.mass_in_kg, self.friction_work_j)
        self.steps += 1
