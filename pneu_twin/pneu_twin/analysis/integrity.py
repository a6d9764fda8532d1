"""Is the data of a step whole?  Gaps in the state stamps, lost messages, setpoints that
do not agree (ROS-free, pure: arrays in, warning strings and intervals out).

- Gaps: the states come one control period apart; a spacing longer than
  :data:`GAP_PERIODS` periods (the period = the median spacing of the axis) is a gap:
  samples lost (a recorder that fell behind, a skipped chunk) or a plant that
  stalled.  Either way there is no data there, and the figures that need it are
  unknown (:func:`~.step.step_figures`).
- Losses: the recorder's own counts (``pneu_twin.recording``); a bag without them has
  unknown losses, which is said once for the run.
- Setpoints: the per-axis setpoints in force at the end of a step must add up to the
  step's total (x_a + x_b = X, to rounding) and must have been set during the step,
  not left over from an earlier one (a splitter answer that never reached the bag).
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pneu_control.contract import (SETPOINT_A_TOPIC, SETPOINT_B_TOPIC, SETPOINT_TOPIC,
                                   STATE_A_TOPIC, STATE_B_TOPIC)

from ..run import SetpointEvents

GAP_PERIODS = 5.0          # a spacing longer than this many periods is a gap
SETPOINT_TOLERANCE_M = 1e-9   # x_a + x_b vs X: float rounding of the split, far below it
# An axis setpoint received this long before the total it answers is from an earlier
# step; less is receipt jitter (the recorder hears the splitter and the user by
# different paths, and dates unstamped setpoints by receipt).
SETPOINT_ORDER_TOLERANCE_S = 0.5
STATE_TOPICS = (STATE_A_TOPIC, STATE_B_TOPIC)
SETPOINT_TOPICS = (SETPOINT_TOPIC, SETPOINT_A_TOPIC, SETPOINT_B_TOPIC)


def sample_period_s(t_s: np.ndarray) -> float | None:
    """The median spacing of samples [s]; None with fewer than 3 samples."""
    if len(t_s) < 3:
        return None
    spacing = np.diff(t_s)
    spacing = spacing[spacing > 0]
    return float(np.median(spacing)) if len(spacing) else None


def find_gaps(t_s: np.ndarray, periods: float = GAP_PERIODS) -> tuple[float | None,
                                                                       list[tuple[float, float]]]:
    """Intervals without samples longer than ``periods`` sample periods.

    :param t_s: sample times [s], increasing.
    :returns: (period [s] or None, [(last sample before, first sample after), ...]).
    """
    period = sample_period_s(t_s)
    if period is None:
        return None, []
    spacing = np.diff(t_s)
    where = np.flatnonzero(spacing > periods * period)
    return period, [(float(t_s[i]), float(t_s[i + 1])) for i in where]


def gap_warning(axis: str, gaps: list[tuple[float, float]], period_s: float,
                t0: float, t1: float, origin_s: float) -> str | None:
    """One line for the gaps of ``axis`` that overlap (t0, t1), None when none do.

    :param origin_s: subtracted from times shown (the start of a wall-clock bag).
    """
    inside = [g for g in gaps if g[0] < t1 and g[1] > t0]
    if not inside:
        return None
    longest = max(inside, key=lambda g: g[1] - g[0])
    many = 'a gap' if len(inside) == 1 else f'{len(inside)} gaps'
    return (f'{axis}: {many} in the state stamps longer than {GAP_PERIODS:g} periods '
            f'({GAP_PERIODS * period_s * 1e3:g} ms), the longest '
            f'{(longest[1] - longest[0]) * 1e3:.0f} ms after t = {longest[0] - origin_s:.3f} s '
            f'({round((longest[1] - longest[0]) / period_s) - 1} samples missing)')


def loss_warnings(losses: Mapping[str, Any] | None) -> tuple[list[str], list[str]]:
    """The recorder's counts as (notes for the run, warnings for every step).

    Unknown losses are a note (said once: a ``ros2 bag record`` bag always has them);
    messages known lost are a warning on every step (the record does not say when).
    """
    if losses is None:
        return (['losses unknown: the bag has no pneu_twin.recording record (not written '
                 'by pneu record, or the recording did not close)'], [])
    notes, warnings = [], []
    for topic in (*STATE_TOPICS, *SETPOINT_TOPICS):
        loss = losses.get(topic)
        if loss is None:
            continue
        if loss.lost is None:
            notes.append(f'{topic}: losses unknown ({loss.method.removeprefix("unknown: ")})')
        elif loss.lost:
            warnings.append(f'{topic}: the recorder lost {loss.lost} of '
                            f'{loss.lost + loss.received} messages during the run '
                            f'({loss.method})')
    return notes, warnings


def setpoint_warnings(setpoint_m: float, t_change_s: float, t_end_s: float,
                      setpoint_a: SetpointEvents, setpoint_b: SetpointEvents,
                      a_m: float | None, b_m: float | None,
                      origin_s: float) -> tuple[list[str], set[str]]:
    """Do the per-axis setpoints in force at the end of a step belong to it?

    :param t_change_s: when the total setpoint changed [s] (before clipping to the
        first sample).
    :param a_m: A's setpoint in force at the step's end [m], None when the run has none.
    :param b_m: B's, likewise.
    :returns: (warnings, axes whose setpoint is not this step's: ``{'a', 'b'}`` subset).
    """
    warnings: list[str] = []
    suspect: set[str] = set()
    if a_m is None and b_m is None:
        return warnings, suspect
    for axis, events, value in (('a', setpoint_a, a_m), ('b', setpoint_b, b_m)):
        if value is None:
            warnings.append(f'{axis.upper()}: no per-axis setpoint in force at the end of '
                            'the step')
            suspect.add(axis)
            continue
        index = int(np.searchsorted(events.t_s, t_end_s, side='left')) - 1
        set_at = float(events.t_s[index])
        if set_at < t_change_s - SETPOINT_ORDER_TOLERANCE_S:
            # Set before this step: the splitter's answer to this step is missing,
            # unless the earlier value already was this step's share.
            warnings.append(f'{axis.upper()}: the setpoint in force ({value * 1e3:.3f} mm) '
                            f'was set at t = {set_at - origin_s:.3f} s, before the step: '
                            "the splitter's answer to this step is not in the bag")
            suspect.add(axis)
    if a_m is not None and b_m is not None and \
            abs(a_m + b_m - setpoint_m) > SETPOINT_TOLERANCE_M + 1e-12 * abs(setpoint_m):
        warnings.append(f'setpoints disagree: A {a_m * 1e3:.3f} mm + B {b_m * 1e3:.3f} mm = '
                        f'{(a_m + b_m) * 1e3:.3f} mm, the total is {setpoint_m * 1e3:.3f} mm')
        suspect |= {'a', 'b'}
    return warnings, suspect
