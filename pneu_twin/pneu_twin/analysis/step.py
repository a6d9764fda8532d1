"""Step-response figures of one sampled response, following MATLAB ``stepinfo``.

ROS-free and pure: arrays in, a frozen :class:`StepFigures` out.  With
``yinit`` = the position before the step and ``yfinal`` = the last sample of the step
(``stepinfo(y, t, yfinal, yinit)`` with its default ``yfinal``), and the normalised
response ``ynorm = (y - yinit) / (yfinal - yinit)``:

- settling time: from the step instant to the first sample after which
  ``|y - yfinal| < band * |yfinal - yinit|`` holds to the end of the step;
- rise time: from the first sample with ``ynorm >= 0.1`` to the first with
  ``ynorm >= 0.9``;
- overshoot: ``100 * max(0, max(ynorm) - 1)`` [%];
- peak: the position furthest in the direction of the step (``y`` at ``max(ynorm)``).
  MATLAB reports ``max|y - yinit|`` instead; a position is what a manipulator needs;
- final value: ``yfinal``; steady-state error: ``yfinal - setpoint``.

Figures are taken at samples, not interpolated between them, exactly as
python-control's ``step_info`` does, so the two agree on a step from zero.

Not settled (the criterion, because ``yfinal`` is the last sample, a response still
moving always looks "in band" just before the end): a response counts as settled
only when it stays in the band over at least the last ``hold_fraction`` (default
20 %) of the step's duration, i.e. the settling time is at most 80 % of the step's
duration.  Otherwise the last sample is no steady state, and every figure relative to
it (settling time, rise time, overshoot, steady-state error) is None; the peak and
the position at the end of the step are still given, they are measured facts.

Gaps (intervals without samples, e.g. states lost by a recorder): no figure is taken
across one as if it were data.  A figure that needs the response inside a gap is
None and :attr:`StepFigures.unknown` says which and why: the peak and overshoot with
any gap in the step (the extreme may lie in it), the rise time with a gap before its
90 % sample, the settling time (and so the steady-state error) with a gap after the
last sample outside the band (the response may have left the band in it, or settled
anywhere inside it), the final value with a gap at the end of the step.  ``settled``
is then None (unknown).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from pneu_control.parameters import Range

DEFAULT_BAND = 0.02
DEFAULT_HOLD_FRACTION = 0.2
# the settling band, as a fraction of the step size (also what the commands' --band takes)
BAND_RANGE = Range(0, 1, low_open=True, high_open=True)
HOLD_FRACTION_RANGE = Range(0, 1, high_open=True)
RISE_LIMITS = (0.1, 0.9)


@dataclass(frozen=True)
class StepFigures:
    """Figures of one response to one step; None where undefined.

    :param settling_time_s: from the step to settling in the band [s]; None unless settled.
    :param rise_time_s: 10 % to 90 % of the way from the initial to the final value [s].
    :param overshoot_pct: beyond the final value, as % of the step's size.
    :param peak_m: the position furthest in the step's direction [m].
    :param final_m: the position at the end of the step [m] (the steady-state value
        when settled).
    :param steady_state_error_m: ``final_m - setpoint`` [m]; None without a setpoint
        or when not settled.
    :param settled: the response stayed in the band long enough (see module docs);
        None when a gap in the data leaves it unknown.
    :param unknown: figures left unknown by gaps in the data, each as
        ``"<figure>: <why>"``.
    """

    settling_time_s: float | None
    rise_time_s: float | None
    overshoot_pct: float | None
    peak_m: float | None
    final_m: float | None
    steady_state_error_m: float | None
    settled: bool | None
    unknown: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict[str, float | None]:
        """The six figures as plain floats / None (``settled`` is implied by
        ``settling_time_s`` not being None; ``unknown`` goes to the step's warnings)."""
        out = asdict(self)
        del out['settled'], out['unknown']
        return out


NO_SAMPLES = StepFigures(None, None, None, None, None, None, settled=False)


def _check_fraction(name: str, value: float, allowed: Range) -> None:
    if not allowed.contains(value):
        raise ValueError(f'{name} must be in {allowed}, got {value!r}')


def _overlaps(gaps: Sequence[tuple[float, float]], t0: float, t1: float) -> tuple[float, float] | None:
    """The first gap (open interval) that overlaps (t0, t1), or None."""
    for g0, g1 in gaps:
        if g0 < t1 and g1 > t0:
            return g0, g1
    return None


def _gap_text(gap: tuple[float, float]) -> str:
    return f'no samples for {(gap[1] - gap[0]) * 1e3:.0f} ms after t = {gap[0]:.3f} s'


def _without_gaps(figures: StepFigures, t: np.ndarray, t_step_s: float,
                  first_settled: int | None, high: int | None,
                  gaps: Sequence[tuple[float, float]], t_end_s: float) -> StepFigures:
    """``figures`` with every figure that needs data inside a gap set to None."""
    unknown = []
    changes: dict[str, object] = {}
    gap = _overlaps(gaps, t_step_s, t_end_s)
    if gap is None:
        return figures
    if figures.peak_m is not None:
        unknown.append(f'peak and overshoot: {_gap_text(gap)} (the extreme may lie there)')
        changes.update(peak_m=None, overshoot_pct=None)
    end_gap = _overlaps(gaps, float(t[-1]), t_end_s) if t_end_s > t[-1] else None
    if end_gap is not None and figures.final_m is not None:
        unknown.append(f'final value: {_gap_text(end_gap)}, at the end of the step')
        changes.update(final_m=None, steady_state_error_m=None, settling_time_s=None,
                       rise_time_s=None, settled=None)
    if figures.settled and 'settled' not in changes:
        last_outside = float(t[first_settled - 1]) if first_settled else t_step_s
        settle_gap = _overlaps(gaps, last_outside, t_end_s)
        if settle_gap is not None:
            unknown.append(f'settling time: {_gap_text(settle_gap)}, after the last sample '
                           'outside the band')
            changes.update(settling_time_s=None, steady_state_error_m=None, settled=None)
        rise_gap = _overlaps(gaps, t_step_s, float(t[high])) if high is not None else None
        if rise_gap is not None:
            unknown.append(f'rise time: {_gap_text(rise_gap)}, before the 90 % sample')
            changes['rise_time_s'] = None
    return replace(figures, unknown=figures.unknown + tuple(unknown), **changes)


def step_figures(t_s: np.ndarray, y_m: np.ndarray, *, t_step_s: float, y_init_m: float,
                 setpoint_m: float | None = None, band: float = DEFAULT_BAND,
                 hold_fraction: float = DEFAULT_HOLD_FRACTION,
                 gaps_s: Sequence[tuple[float, float]] = (),
                 t_end_s: float | None = None) -> StepFigures:
    """Step-response figures of the samples of one step.

    :param t_s: sample times [s], increasing; samples before ``t_step_s`` are ignored,
        the last sample ends the step.
    :param y_m: response at those times [m].
    :param t_step_s: the step instant [s]; times are measured from it.
    :param y_init_m: the response before the step [m] (MATLAB's ``yinit``).
    :param setpoint_m: the setpoint after the step [m], for the steady-state error.
    :param band: settling band as a fraction of ``|yfinal - yinit|``, in (0, 1).
    :param hold_fraction: least fraction of the step's duration the response must
        end inside the band to count as settled, in [0, 1).
    :param gaps_s: intervals (start, end) [s] without samples: figures that need data
        inside one are None (see the module docs).
    :param t_end_s: the end of the step [s] (default: the last sample), for a gap at
        its end.
    :raises ValueError: for a band or hold fraction out of range, or arrays of unequal
        length.
    """
    _check_fraction('band', band, BAND_RANGE)
    _check_fraction('hold_fraction', hold_fraction, HOLD_FRACTION_RANGE)
    t = np.asarray(t_s, dtype=np.float64)
    y = np.asarray(y_m, dtype=np.float64)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError(f't_s and y_m must be 1-D of equal length, got {t.shape} and {y.shape}')
    inside_step = t >= t_step_s
    t, y = t[inside_step], y[inside_step]
    if len(t) == 0:
        return NO_SAMPLES
    end = float(t[-1]) if t_end_s is None else max(float(t_end_s), float(t[-1]))

    def checked(figures: StepFigures, first_settled: int | None = None,
                high: int | None = None) -> StepFigures:
        return _without_gaps(figures, t, t_step_s, first_settled, high, gaps_s, end) \
            if gaps_s else figures

    y_final = float(y[-1])
    size = y_final - y_init_m
    if size == 0.0 or not math.isfinite(size):
        # No step to speak of: nothing is relative to it; report what was measured.
        peak = float(y[int(np.argmax(np.abs(y - y_init_m)))])
        return checked(StepFigures(None, None, None, peak, y_final, None, settled=False))
    y_norm = (y - y_init_m) / size
    peak_m = float(y[int(np.argmax(y_norm))])

    outside = np.flatnonzero(np.abs(y - y_final) >= band * abs(size))
    first_settled = 0 if len(outside) == 0 else int(outside[-1]) + 1  # < len: last is in
    duration = float(t[-1] - t_step_s)
    held = float(t[-1] - t[first_settled])
    if duration <= 0.0 or held < hold_fraction * duration:
        return checked(StepFigures(None, None, None, peak_m, y_final, None, settled=False))

    low = int(np.argmax(y_norm >= RISE_LIMITS[0]))     # exists: y_norm[-1] == 1
    high = int(np.argmax(y_norm >= RISE_LIMITS[1]))
    return checked(StepFigures(
        settling_time_s=float(t[first_settled] - t_step_s),
        rise_time_s=float(t[high] - t[low]),
        overshoot_pct=float(100.0 * max(0.0, float(np.max(y_norm)) - 1.0)),
        peak_m=peak_m,
        final_m=y_final,
        steady_state_error_m=None if setpoint_m is None else y_final - float(setpoint_m),
        settled=True), first_settled, high)
