"""Every step of a run analysed for cylinder A, cylinder B and the total X = x_a + x_b.

ROS-free: a :class:`~pneu_twin.run.Run` in (bag or offline simulation), a frozen
:class:`RunAnalysis` out, shared by ``pneu analyse`` and ``pneu simulate``.

A step starts at a change of the total setpoint (:meth:`Run.setpoint_changes`) and
ends where the next one starts, or with the data.  A setpoint set before the first
sample (latched before the run began) starts its step at the first sample: the run
cannot tell how much earlier it was set.  Times are measured from the change of the
total setpoint for all three responses, so the splitter's delay counts, as a user sees
it.  A and B are judged against their own setpoints in force at the end of the step
(``/pneu/a/setpoint``, ``/pneu/b/setpoint``), None when the run has none.

Every step is checked (:mod:`.integrity`) and says what is wrong with its data in
``warnings``: gaps in the state stamps, the recorder's lost messages, per-axis
setpoints that do not add up to the total or are left over from an earlier step, a
step that ends before it starts, and every figure left unknown by a gap.  No figure
is computed across a gap (see :mod:`.step`); X = x_a + x_b is not formed inside a gap
of B's states.  A wall-clock bag's times are also given from its start
(``t_step_from_start_s``), the absolute stamps kept.  A recording's tail is checked
against the plant's end-of-run record (:mod:`.tail`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..run import MIN_STEP_M, Run, SetpointEvents
from .integrity import find_gaps, gap_warning, loss_warnings, setpoint_warnings
from .step import DEFAULT_BAND, DEFAULT_HOLD_FRACTION, NO_SAMPLES, StepFigures, step_figures
from .tail import TailCheck, recorded_ends, with_tail

# Times beyond this [s] are wall-clock (epoch) stamps, shown from the start of the run.
EPOCH_LIKE_S = 1e5


@dataclass(frozen=True)
class StepAnalysis:
    """One step of a run.

    :param t_step_s: the instant the total setpoint changed [s].
    :param t_end_s: the end of the step: the next change, or the last sample [s].
    :param setpoint_m: the total setpoint X after the change [m].
    :param setpoint_a_m: cylinder A's setpoint in force at the end of the step [m].
    :param setpoint_b_m: cylinder B's setpoint in force at the end of the step [m].
    :param warnings: what is wrong with the step's data, one line each (empty: nothing).
    :param origin_s: the start of the run [s] (its first state); times are shown from
        it when it is a wall-clock stamp.
    """

    t_step_s: float
    t_end_s: float
    setpoint_m: float
    total: StepFigures
    a: StepFigures
    b: StepFigures
    setpoint_a_m: float | None = None
    setpoint_b_m: float | None = None
    warnings: tuple[str, ...] = ()
    origin_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {'t_step_s': self.t_step_s, 't_step_from_start_s': self.t_step_s - self.origin_s,
                't_end_s': self.t_end_s, 'setpoint_m': self.setpoint_m,
                'total': self.total.to_dict(), 'a': self.a.to_dict(), 'b': self.b.to_dict(),
                'warnings': list(self.warnings)}


@dataclass(frozen=True)
class RunAnalysis:
    """The step figures of a whole run.

    :param steps: one entry per setpoint change, in time order.
    :param band: settling band used, fraction of each step's size.
    :param truncated: the run's source was cut short (its last step may be incomplete).
    :param source: where the run came from (bag path, ``simulation``).
    :param notes: how the source was read (skipped chunks, a missing summary, ...).
    :param losses: per topic the recorder's counts (``received``, ``lost``,
        ``method``), None when unknown.
    :param origin_s: the run's first state [s].
    :param tail: a recording's tail check (:mod:`.tail`); None if not a recording.
    """

    steps: tuple[StepAnalysis, ...]
    band: float = DEFAULT_BAND
    truncated: bool = False
    source: str = ''
    notes: tuple[str, ...] = ()
    losses: dict[str, Any] | None = None
    origin_s: float = 0.0
    tail: TailCheck | None = None

    @property
    def wall_clock(self) -> bool:
        """The run is timed by wall-clock (epoch) stamps."""
        return self.origin_s > EPOCH_LIKE_S

    def to_dict(self) -> dict[str, Any]:
        """``{"start_s", "losses", "notes", "steps": [{"t_step_s", "t_step_from_start_s",
        "t_end_s", "setpoint_m", "total", "a", "b", "warnings"}, ...]}``, each of
        total/a/b with ``settling_time_s``, ``rise_time_s``, ``overshoot_pct``,
        ``peak_m``, ``final_m``, ``steady_state_error_m`` (None = null when undefined,
        not settled, or unknown for a gap: the step's ``warnings`` say which).
        ``losses`` is null when unknown.  A truncated run adds ``"truncated": true``, a
        recording ``"tail"`` (:meth:`.tail.TailCheck.to_dict`)."""
        out: dict[str, Any] = {
            'start_s': self.origin_s,
            'losses': None if self.losses is None else
            {t: {'received': v.received, 'lost': v.lost, 'method': v.method}
             for t, v in sorted(self.losses.items())},
            'notes': list(self.notes),
            'steps': [step.to_dict() for step in self.steps]}
        if self.truncated:
            out['truncated'] = True
        if self.tail is not None:
            out['tail'] = self.tail.to_dict()
        return out

    def to_json(self, indent: int | None = 2) -> str:
        """:meth:`to_dict` as strict JSON (no NaN: undefined is null)."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)


def _in_force(events: SetpointEvents, t_s: float) -> float | None:
    """The setpoint set last before ``t_s`` [m], None when none was."""
    index = int(np.searchsorted(events.t_s, t_s, side='left')) - 1
    return float(events.position_m[index]) if index >= 0 else None


def _position_before(t_s: np.ndarray, y_m: np.ndarray, t_step_s: float) -> float:
    """The last sample at or before the step (the first sample if the step precedes all)."""
    index = max(int(np.searchsorted(t_s, t_step_s, side='right')) - 1, 0)
    return float(y_m[index])


def total_series(a_t_s: np.ndarray, a_m: np.ndarray, b_t_s: np.ndarray, b_m: np.ndarray,
                 gaps_b: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """X = x_a + x_b on A's time base (as :meth:`Run.total_position_m`), without A's
    samples inside a gap of B (X there would be B interpolated: not data).

    :returns: (t [s], X [m]).
    """
    if len(a_t_s) == len(b_t_s) and np.array_equal(a_t_s, b_t_s):
        t_total, x_total = a_t_s, a_m + b_m
    else:
        t_total, x_total = a_t_s, a_m + np.interp(a_t_s, b_t_s, b_m)
    if gaps_b:
        inside = np.zeros(len(t_total), dtype=bool)
        for g0, g1 in gaps_b:
            inside |= (t_total > g0) & (t_total < g1)
        t_total, x_total = t_total[~inside], x_total[~inside]
    return t_total, x_total


@dataclass(frozen=True)
class StepContext:
    """What every step of a run needs to know about the whole run.

    :param first_sample_s: the run's first state [s].
    :param last_sample_s: its last state [s].
    :param setpoint_a: A's setpoint events; :param setpoint_b: B's.
    :param band: settling band, fraction of the step's size.
    """

    first_sample_s: float
    last_sample_s: float
    setpoint_a: SetpointEvents
    setpoint_b: SetpointEvents
    band: float

    @property
    def origin_s(self) -> float:
        """Subtracted from times shown: the first state of a wall-clock run, else 0."""
        return self.first_sample_s if self.first_sample_s > EPOCH_LIKE_S else 0.0


@dataclass(frozen=True)
class StepParts:
    """A step analysed except for the warnings that depend on the whole run (the gap
    lines, which quote the run's sample period, and the recorder's losses), which
    :meth:`assemble` puts in their place."""

    step: StepAnalysis
    before: tuple[str, ...]
    after: tuple[str, ...]

    def assemble(self, gap_lines: list[str], run_warnings: list[str]) -> StepAnalysis:
        return replace(self.step, warnings=(*self.before, *gap_lines, *run_warnings,
                                            *self.after))


def step_gap_lines(t_step_s: float, t_end_s: float, gaps: dict[str, list[tuple[float, float]]],
                   periods: dict[str, float | None], origin_s: float) -> list[str]:
    """The gap warnings of one step, A's then B's (see :func:`.integrity.gap_warning`)."""
    lines = []
    for axis in ('a', 'b'):
        period = periods[axis]
        line = gap_warning(axis.upper(), gaps[axis], period, t_step_s, t_end_s, origin_s) \
            if period is not None else None
        if line:
            lines.append(line)
    return lines


def step_bounds(changes: SetpointEvents, k: int, context: StepContext) -> tuple[float, float, bool]:
    """(start [s], end [s], is the last step) of step ``k``: from the change (or the first
    sample, if later) to the next change, or to the last sample."""
    t_step = max(float(changes.t_s[k]), context.first_sample_s)
    last_step = k + 1 == len(changes.t_s)
    t_end = context.last_sample_s if last_step else float(changes.t_s[k + 1])
    return t_step, t_end, last_step


def analyse_step(changes: SetpointEvents, k: int, context: StepContext,
                 responses: dict[str, tuple[np.ndarray, np.ndarray]],
                 gaps: dict[str, list[tuple[float, float]]]) -> StepParts:
    """Analyse step ``k`` of ``changes`` for X, A and B.

    The arrays of ``responses`` (``'total'``, ``'a'``, ``'b'``: times [s], positions [m])
    may be the whole run's or any stretch of it that holds the step's samples, the last
    sample before it and, for each axis, the first sample after it; ``gaps`` (the same
    keys) must hold at least every gap overlapping the step, in the run's order.
    """
    t_change, setpoint = float(changes.t_s[k]), float(changes.position_m[k])
    t_step, t_end, last_step = step_bounds(changes, k, context)
    origin = context.origin_s
    # The step's samples: from its instant up to the next step (excluded), or all
    # that remain for the last one; axis setpoints in force at that end.
    lookup = np.inf if last_step else t_end
    setpoints = {'total': setpoint, 'a': _in_force(context.setpoint_a, lookup),
                 'b': _in_force(context.setpoint_b, lookup)}
    before: list[str] = []
    if t_end <= t_step:
        before.append(f'the step ends (t = {t_end - origin:.3f} s, the last state) '
                      f'before it starts (t = {t_step - origin:.3f} s): no state after '
                      'the setpoint change, nothing to analyse')
    after, suspect = setpoint_warnings(setpoint, t_change, lookup,
                                       context.setpoint_a, context.setpoint_b,
                                       setpoints['a'], setpoints['b'], origin)
    figures = {}
    for name, (t, y) in responses.items():
        if len(t) == 0 or t_end <= t_step:
            figures[name] = NO_SAMPLES
            continue
        window = slice(int(np.searchsorted(t, t_step, side='left')),
                       int(np.searchsorted(t, t_end, side='right' if last_step else 'left')))
        figures[name] = step_figures(
            t[window], y[window], t_step_s=t_step,
            y_init_m=_position_before(t, y, t_step), setpoint_m=setpoints[name],
            band=context.band, hold_fraction=DEFAULT_HOLD_FRACTION, gaps_s=gaps[name],
            t_end_s=t_end)
        if name in suspect and figures[name].steady_state_error_m is not None:
            figures[name] = replace(figures[name], steady_state_error_m=None, unknown=(
                *figures[name].unknown,
                'steady-state error: its setpoint is not known to be this step\'s'))
    label = {'total': 'X', 'a': 'A', 'b': 'B'}
    for name, figure in figures.items():
        after += [f'{label[name]} {reason}' for reason in figure.unknown]
    step = StepAnalysis(t_step_s=t_step, t_end_s=t_end, setpoint_m=setpoint,
                        total=figures['total'], a=figures['a'], b=figures['b'],
                        setpoint_a_m=setpoints['a'], setpoint_b_m=setpoints['b'],
                        origin_s=context.first_sample_s)
    return StepParts(step, tuple(before), tuple(after))


def analyse_run(run: Run, band: float = DEFAULT_BAND) -> RunAnalysis:
    """Find every setpoint change of ``run`` and analyse each step for A, B and X.

    :param run: the run (bag or simulation).
    :param band: settling band, fraction of each step's size, in (0, 1).
    :raises ValueError: for a band out of range.
    """
    if not (0.0 < band < 1.0):
        raise ValueError(f'band must be in (0, 1), got {band!r}')
    changes = run.setpoint_changes(MIN_STEP_M)
    period_a, gaps_a = find_gaps(run.a.t_s)
    period_b, gaps_b = find_gaps(run.b.t_s)
    t_total, x_total = total_series(run.a.t_s, run.a.position_m, run.b.t_s,
                                    run.b.position_m, gaps_b)
    gaps = {'total': sorted(gaps_a + gaps_b), 'a': gaps_a, 'b': gaps_b}
    periods = {'a': period_a, 'b': period_b}
    responses = {'total': (t_total, x_total), 'a': (run.a.t_s, run.a.position_m),
                 'b': (run.b.t_s, run.b.position_m)}
    first_sample = min((float(t[0]) for t, _ in responses.values() if len(t)), default=0.0)
    last_sample = max((float(t[-1]) for t, _ in responses.values() if len(t)), default=0.0)
    context = StepContext(first_sample, last_sample, run.setpoint_a, run.setpoint_b, band)
    loss_notes, run_warnings = loss_warnings(run.losses)
    steps = []
    for k in range(len(changes.t_s)):
        t_step, t_end, _ = step_bounds(changes, k, context)
        parts = analyse_step(changes, k, context, responses, gaps)
        steps.append(parts.assemble(
            step_gap_lines(t_step, t_end, gaps, periods, context.origin_s), run_warnings))
    return with_tail(RunAnalysis(tuple(steps), band=band, truncated=run.truncated,
                                 source=run.source, notes=(*run.notes, *loss_notes),
                                 losses=run.losses, origin_s=first_sample),
                     run.end_records, recorded_ends(run.a.t_s, run.b.t_s), run.run_ids)
