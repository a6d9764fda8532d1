"""A run of the manipulator as time series: the common currency of simulation and bags.

ROS-free.  The offline simulation produces a :class:`Run`, the bag reader produces a
:class:`Run`, and the analysis and the plots take a :class:`Run`; so a recorded run
and a simulated one are analysed by the same code.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

# Setpoint changes at or below this [m] are not steps (a re-sent setpoint, rounding).
MIN_STEP_M = 1e-6


@dataclass(frozen=True)
class AxisSeries:
    """Transducer time series of one cylinder, sorted by time.

    :param t_s: sample times [s] (sim time in sim-time runs), strictly increasing.
    :param position_m: piston position [m], 0 = retracted.
    :param velocity_m_s: piston velocity [m/s], positive extending.
    :param pressure_cap_pa: cap-side chamber pressure [Pa, absolute].
    :param pressure_rod_pa: rod-side chamber pressure [Pa, absolute].
    """

    t_s: np.ndarray
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    pressure_cap_pa: np.ndarray
    pressure_rod_pa: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.t_s)
        for name in ('position_m', 'velocity_m_s', 'pressure_cap_pa', 'pressure_rod_pa'):
            if len(getattr(self, name)) != n:
                raise ValueError(f'AxisSeries.{name}: {len(getattr(self, name))} samples, '
                                 f't_s has {n}')


@dataclass(frozen=True)
class SetpointEvents:
    """A piecewise-constant setpoint as the instants it was set.

    :param t_s: times the setpoint was received [s], non-decreasing.
    :param position_m: the setpoint from that instant on [m].
    """

    t_s: np.ndarray
    position_m: np.ndarray

    @classmethod
    def empty(cls) -> 'SetpointEvents':
        return cls(np.zeros(0), np.zeros(0))


@dataclass(frozen=True)
class Run:
    """One run: both cylinders' series and the setpoints that drove them.

    :param a: cylinder A (coarse, fixed to the frame).
    :param b: cylinder B (fine, riding on A's rod).
    :param setpoint: total setpoint X = x_a + x_b events (``/pneu/setpoint``).
    :param setpoint_a: cylinder A's setpoint events (``/pneu/a/setpoint``), may be empty.
    :param setpoint_b: cylinder B's setpoint events (``/pneu/b/setpoint``), may be empty.
    :param truncated: the source ended early (a bag cut short); the series hold what
        could be read.
    :param source: where the run came from (a file path, or ``simulation``).
    :param notes: how the source was read, one line each (skipped chunks, a missing
        summary, where a cut file ends); empty for a clean read.
    :param losses: per topic, the recorder's delivery counts (objects with
        ``received``, ``lost`` (None = unknown) and ``method``); None when unknown (a
        bag without the recorder's record); a simulation loses nothing (``{}``).
    :param end_records: a recording's end-of-run records of the plant (RunEnd columns,
        empty when it has none); None for a run that is not a recording (a simulation).
    :param run_ids: per axis (``'a'``, ``'b'``), the plant's run id on the last state of a
        recording (its ``header.frame_id``; None or empty when it carries none).
    """

    a: AxisSeries
    b: AxisSeries
    setpoint: SetpointEvents
    setpoint_a: SetpointEvents = field(default_factory=SetpointEvents.empty)
    setpoint_b: SetpointEvents = field(default_factory=SetpointEvents.empty)
    truncated: bool = False
    source: str = ''
    notes: tuple[str, ...] = ()
    losses: dict[str, Any] | None = field(default_factory=dict)
    end_records: dict[str, np.ndarray] | None = None
    run_ids: dict[str, str | None] | None = None

    def total_position_m(self) -> tuple[np.ndarray, np.ndarray]:
        """Total position X = x_a + x_b [m] on A's time base (B linearly interpolated).

        :returns: (t_s, X_m).
        """
        a, b = self.a, self.b
        if len(a.t_s) == len(b.t_s) and np.array_equal(a.t_s, b.t_s):
            return a.t_s, a.position_m + b.position_m
        return a.t_s, a.position_m + np.interp(a.t_s, b.t_s, b.position_m)

    def position_at(self, axis: str, t_s: float) -> float:
        """Position [m] of ``axis`` (``'a'``, ``'b'`` or ``'total'``) at ``t_s`` [s]:
        the last sample at or before ``t_s``, or the first sample when there is none.

        :raises ValueError: when the axis has no samples.
        """
        if axis == 'total':
            times, positions = self.total_position_m()
        elif axis in ('a', 'b'):
            series = self.a if axis == 'a' else self.b
            times, positions = series.t_s, series.position_m
        else:
            raise ValueError(f"axis {axis!r}: 'a', 'b' or 'total'")
        if len(times) == 0:
            raise ValueError(f'axis {axis}: no samples')
        index = max(int(np.searchsorted(times, t_s, side='right')) - 1, 0)
        return float(positions[index])

    def setpoint_changes(self, min_step_m: float = MIN_STEP_M) -> SetpointEvents:
        """The events of :attr:`setpoint` that change it: the steps of the run.

        An event is a change when it differs by more than ``min_step_m`` [m] from the
        setpoint before it; for the first event (no setpoint known before it) from the
        total position X at that instant.  Re-sent, unchanged setpoints are not steps.

        :param min_step_m: smallest change that counts as a step [m].
        """
        sp = self.setpoint
        if len(sp.t_s) == 0 or len(self.a.t_s) == 0 or len(self.b.t_s) == 0:
            return SetpointEvents.empty()
        keep = np.zeros(len(sp.t_s), dtype=bool)
        keep[0] = abs(sp.position_m[0] - self.position_at('total', sp.t_s[0])) > min_step_m
        keep[1:] = np.abs(np.diff(sp.position_m)) > min_step_m
        return SetpointEvents(sp.t_s[keep], sp.position_m[keep])
