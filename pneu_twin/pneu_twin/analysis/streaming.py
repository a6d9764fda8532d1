"""The analysis of a run fed batch by batch, step by step: memory holds one step's
positions, not the run (ROS-free, pure: arrays in, a :class:`RunAnalysis` out).

It gives exactly what :func:`~.run_analysis.analyse_run` gives on the whole run (the
same per-step code, :func:`~.run_analysis.analyse_step`, on the stretch of samples a
step needs), under conditions it checks; when one fails it raises :class:`NotStreamable`
and the caller analyses the whole run instead:

- the states of each axis arrive in time order (equal times are a resent state, the
  first is kept, as the whole-run sort does); a bag written by a recorder is;
- setpoints come in time order relative to the steps: a setpoint dated before the end
  of a step already analysed (heard after the states that follow it) cannot be
  streamed; one dated later only moves the steps still open;
- the sample period (the median spacing of an axis over the whole run) decides what
  is a gap, and is only known at the end.  Each step is analysed with the median of
  the spacings seen so far, and at the end the run's period must judge every spacing
  as it was judged (:mod:`.stream_axis` keeps the bounds).  The gap lines, which quote
  the period, are written at the end.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..run import MIN_STEP_M, SetpointEvents
from .integrity import loss_warnings
from .run_analysis import (EPOCH_LIKE_S, RunAnalysis, StepContext, StepParts, analyse_step,
                           step_bounds, step_gap_lines, total_series)
from .step import DEFAULT_BAND
from .stream_axis import NotStreamable, StreamedAxis
from .tail import with_tail


@dataclass
class _Done:
    """A step analysed: its parts, its bounds [s] and the gaps [s] it was judged with."""

    parts: StepParts
    t_step_s: float
    t_end_s: float
    gaps: dict[str, list[tuple[float, float]]]


class StreamingAnalysis:
    """Feed the states of both axes in time order (:meth:`add_states`), then
    :meth:`finish`; steps are analysed, and their samples dropped, as soon as both axes
    have passed their end; setpoints are fed as they come (:meth:`add_setpoints`).

    :param band: settling band, fraction of each step's size, in (0, 1).
    :raises ValueError: a band outside (0, 1).
    """

    def __init__(self, band: float = DEFAULT_BAND) -> None:
        if not (0.0 < band < 1.0):
            raise ValueError(f'band must be in (0, 1), got {band!r}')
        self.band = band
        self.axes = {'a': StreamedAxis(), 'b': StreamedAxis()}
        # Setpoint events per topic key ('total', 'a', 'b') in arrival order.
        self.events: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {
            'total': [], 'a': [], 'b': []}
        self.sorted: dict[str, SetpointEvents] = {k: SetpointEvents.empty() for k in self.events}
        self.first_judged: float | None = None   # the first total event, once judged
        self.changes: SetpointEvents | None = None
        self.done: list[_Done] = []
        self.frozen_until = -math.inf           # the end of the last step analysed

    @property
    def setpoint(self) -> SetpointEvents:
        return self.sorted['total']

    @property
    def setpoint_a(self) -> SetpointEvents:
        return self.sorted['a']

    @property
    def setpoint_b(self) -> SetpointEvents:
        return self.sorted['b']

    def add_setpoints(self, which: str, t_s: np.ndarray, position_m: np.ndarray) -> None:
        """Setpoint events of ``which`` (``'total'``, ``'a'``, ``'b'``) in arrival order,
        dated [s] as :func:`~pneu_twin.bag.run_reader.setpoint_events` dates them.

        :raises NotStreamable: an event dated before the end of a step already analysed.
        """
        if len(t_s) == 0:
            return
        if float(np.min(t_s)) < self.frozen_until:
            raise NotStreamable('a setpoint dated inside a step already analysed')
        self.events[which].append((np.asarray(t_s, dtype=float), np.asarray(position_m)))
        times = np.concatenate([t for t, _ in self.events[which]])
        positions = np.concatenate([p for _, p in self.events[which]])
        order = np.argsort(times, kind='stable')        # as the whole-bag reader sorts
        self.sorted[which] = SetpointEvents(t_s=times[order], position_m=positions[order])
        if which == 'total' and self.changes is not None:
            if float(self.setpoint.t_s[0]) != self.first_judged:
                raise NotStreamable('a total setpoint before the first one, after judging it')
            self._changes_from(bool(self.changes_keep_first))
        self._advance(final=False)

    # -- feeding ------------------------------------------------------------------
    def add_states(self, axis: str, times_ns: np.ndarray, position_m: np.ndarray) -> None:
        """States of ``axis`` (``'a'`` or ``'b'``), times [ns] on the run's clock,
        positions [m], later than every state of that axis given before.

        :raises NotStreamable: states out of time order.
        """
        self.axes[axis].add(times_ns, position_m)
        self._advance(final=False)

    # -- the steps ----------------------------------------------------------------
    def _context(self, last_sample_s: float) -> StepContext:
        a, b = self.axes['a'], self.axes['b']
        return StepContext(min(a.first_s, b.first_s), last_sample_s,   # type: ignore[type-var]
                           self.setpoint_a, self.setpoint_b, self.band)

    def _local(self) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]],
                              dict[str, list[tuple[float, float]]]]:
        """Responses and gaps of the buffered samples, with the periods seen so far."""
        a, b = self.axes['a'], self.axes['b']
        gaps_a, gaps_b = a.gaps(a.spacings.median()), b.gaps(b.spacings.median())
        t_total, x_total = total_series(a.t_s, a.position_m, b.t_s, b.position_m, gaps_b)
        responses = {'total': (t_total, x_total), 'a': (a.t_s, a.position_m),
                     'b': (b.t_s, b.position_m)}
        return responses, {'total': sorted(gaps_a + gaps_b), 'a': gaps_a, 'b': gaps_b}

    def _judge_first_event(self, final: bool) -> bool:
        """Decide whether the first total setpoint changes the setpoint (it does when it
        differs from X at its instant, see :meth:`Run.setpoint_changes`)."""
        sp = self.setpoint
        a, b = self.axes['a'], self.axes['b']
        if len(a.t_s) == 0 or len(b.t_s) == 0:
            if final:
                self.changes = SetpointEvents.empty()
            return final
        t0 = float(sp.t_s[0])
        responses, _ = self._local()
        t_total, x_total = responses['total']
        # X is known for A's samples up to B's last one (B's gaps and values there are).
        known = int(np.searchsorted(t_total, float(b.t_s[-1]), side='right'))
        if not final and not (known > 0 and t_total[known - 1] > t0):
            return False
        index = max(int(np.searchsorted(t_total[:known] if not final else t_total, t0,
                                        side='right')) - 1, 0)
        self.first_judged = t0
        self._changes_from(abs(sp.position_m[0] - float(x_total[index])) > MIN_STEP_M)
        return True

    def _changes_from(self, keep_first: bool) -> None:
        sp = self.setpoint
        self.changes_keep_first = keep_first
        keep = np.zeros(len(sp.t_s), dtype=bool)
        keep[0] = keep_first
        keep[1:] = np.abs(np.diff(sp.position_m)) > MIN_STEP_M
        self.changes = SetpointEvents(sp.t_s[keep], sp.position_m[keep])

    def _advance(self, final: bool) -> None:
        if len(self.setpoint.t_s) == 0:
            return
        if self.changes is None and not self._judge_first_event(final):
            return
        changes = self.changes
        assert changes is not None
        a, b = self.axes['a'], self.axes['b']
        while len(self.done) < len(changes.t_s):
            k = len(self.done)
            if k + 1 < len(changes.t_s):
                t_next = float(changes.t_s[k + 1])
                # Both axes past the end: the gap across it and B around A's last
                # samples are known.
                if not final and not (len(a.t_s) and len(b.t_s) and a.t_s[-1] >= t_next
                                      and b.t_s[-1] >= t_next):
                    return
                context = self._context(math.nan)     # not the last step: unused
            elif not final:
                return
            else:
                context = self._context(max(float(a.t_s[-1]), float(b.t_s[-1])))
            t_step, t_end, _ = step_bounds(changes, k, context)
            responses, gaps = self._local()
            parts = analyse_step(changes, k, context, responses, gaps)
            self.done.append(_Done(parts, t_step, t_end, gaps))
            self.frozen_until = t_end if k + 1 < len(changes.t_s) else math.inf
            if k + 1 < len(changes.t_s):
                self._drop_before_step(responses['total'][0],
                                       max(float(changes.t_s[k + 1]), context.first_sample_s))

    def _drop_before_step(self, t_total: np.ndarray, t_step_s: float) -> None:
        """Keep what the next step needs: from X's last sample at or before its start (A
        from there, B from its last sample at or before that)."""
        index = int(np.searchsorted(t_total, t_step_s, side='right')) - 1
        if index < 0:
            return
        keep_from = float(t_total[index])
        a, b = self.axes['a'], self.axes['b']
        a.drop_before(keep_from)
        b_index = int(np.searchsorted(b.t_s, keep_from, side='right')) - 1
        if b_index > 0:
            b.drop_before(float(b.t_s[b_index]))

    # -- the end ------------------------------------------------------------------
    def finish(self, *, losses: dict[str, Any] | None, truncated: bool = False, source: str = '',
               notes: tuple[str, ...] = (),
               end_records: dict[str, np.ndarray] | None = None,
               run_ids: dict[str, str | None] | None = None) -> RunAnalysis:
        """Analyse the last step and put the run-wide lines in every step.

        :param losses: the recorder's per-topic counts, None when unknown.
        :param end_records: a recording's RunEnd columns (:mod:`.tail`); None: no recording.
        :param run_ids: per axis, the run id of the last state (:func:`.tail.check_tail`).
        :raises NotStreamable: when the run's periods judge a spacing otherwise than
            the streaming did (the caller analyses the whole run).
        """
        self._advance(final=True)
        periods = {name: axis.spacings.median() for name, axis in self.axes.items()}
        for name, axis in self.axes.items():
            if not axis.period_holds(periods[name]):
                raise NotStreamable(f'the period of {name.upper()} moved a gap')
        loss_notes, run_warnings = loss_warnings(losses)
        a, b = self.axes['a'], self.axes['b']
        first = min((x.first_s for x in (a, b) if x.first_s is not None), default=0.0)
        origin = first if first > EPOCH_LIKE_S else 0.0
        steps = tuple(done.parts.assemble(
            step_gap_lines(done.t_step_s, done.t_end_s, done.gaps, periods, origin),
            run_warnings) for done in self.done)
        recorded = {name: (axis.count, None if axis.last_ns is None else axis.last_ns / 1e9)
                    for name, axis in self.axes.items()}
        return with_tail(RunAnalysis(steps, band=self.band, truncated=truncated, source=source,
                                     notes=(*notes, *loss_notes), losses=losses, origin_s=first),
                         end_records, recorded, run_ids)
