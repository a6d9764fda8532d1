"""Per-trial figures of the fidelity study: settling time of X and stick intervals.

The settling time is the one ``pneu simulate`` reports (the analysis of
:mod:`pneu_twin.analysis.step` on the run, default 2 % band): the same function the
calibration's table residual uses, so the study, the fit and the command agree.
"""
from __future__ import annotations

import numpy as np

from ..model import kernel as k
from ..model.closed_loop import SimulationResult
from ..model.closed_loop import settling_time_s as _settling_time_s

# A piston is "at rest" below this speed.  With exact (set-valued) static friction a
# stuck piston has v = 0 exactly; the tolerance only absorbs rounding.
REST_SPEED_M_S = 1e-6
# A rest shorter than this many control instants is a velocity reversal, not a stick.
MIN_REST_SAMPLES = 2


def stick_intervals(velocity_m_s: np.ndarray, position_m: np.ndarray, stroke_m: float,
                    rest_speed_m_s: float = REST_SPEED_M_S,
                    min_samples: int = MIN_REST_SAMPLES) -> int:
    """Count the stick intervals of one axis: rests after the piston has moved, away from
    its end stops, after which it moves again (the steps of a stick-slip staircase; the
    final rest is not counted).

    :param velocity_m_s: the piston's velocity at each control instant [m/s].
    :param position_m: its position at the same instants [m].
    :param stroke_m: its stroke [m] (rests at 0 or at the stroke are end stops).
    :param rest_speed_m_s: below this speed the piston is at rest [m/s].
    :param min_samples: the shortest rest counted, in control instants.
    """
    resting = np.abs(velocity_m_s) <= rest_speed_m_s
    moving = np.flatnonzero(~resting)
    if len(moving) == 0:
        return 0
    count = 0
    i, last = int(moving[0]), int(moving[-1])
    end_stop = 1e-9
    while i <= last:
        if not resting[i]:
            i += 1
            continue
        j = i
        while j <= last and resting[j]:
            j += 1
        at_stop = position_m[i] <= end_stop or position_m[i] >= stroke_m - end_stop
        if j - i >= min_samples and not at_stop and j <= last:
            count += 1
        i = j
    return count


def trial_sticks(result: SimulationResult) -> int:
    """Stick intervals of both axes of one run (see :func:`stick_intervals`)."""
    s = result.states
    params = result.params
    return (stick_intervals(s[:, k.V], s[:, k.X], params.cylinder_a.stroke_m)
            + stick_intervals(s[:, k.STATE_AXIS + k.V], s[:, k.STATE_AXIS + k.X],
                              params.cylinder_b.stroke_m))


def settling_time_s(result: SimulationResult) -> float | None:
    """Settling time of X [s] (2 % band), None when not settled: as ``pneu simulate``."""
    return _settling_time_s(result)


def rms_error_s(simulated_s: list[float | None], observed_s: list[float],
                duration_s: float) -> float:
    """RMS of simulated minus observed settling times [s]; a trial that does not settle
    counts as settling at the run's duration (as the calibration's residual does), a
    lower bound on its true error."""
    sim = np.array([duration_s if t is None else t for t in simulated_s])
    return float(np.sqrt(np.mean((sim - np.asarray(observed_s)) ** 2)))
