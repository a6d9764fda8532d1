"""One axis of a run as it streams: the positions a step still needs, and what every
spacing between samples was judged (ROS-free; used by :mod:`.streaming`).

The sample period (the median spacing of an axis over the whole run) decides what is
a gap, and is only known at the end.  So each step is judged with the median of the
spacings seen so far, and every spacing then judged is remembered as a bound (the
largest judged no gap, the smallest judged a gap): at the end the run's period must
put every one of them on the same side (:meth:`StreamedAxis.period_holds`).  The
median is exact: spacings are counted per distinct value (:class:`_SpacingCounts`),
which a run sampled on a clock keeps few.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .integrity import GAP_PERIODS


class NotStreamable(Exception):
    """The run cannot be analysed as it streams (see the module docs): analyse it whole."""


class _SpacingCounts:
    """Every spacing seen, as sorted distinct values and their counts: the exact median."""

    def __init__(self) -> None:
        self.values = np.zeros(0)
        self.counts = np.zeros(0, dtype=np.int64)

    def add(self, spacings: np.ndarray) -> None:
        if len(spacings) == 0:
            return
        values = np.concatenate([self.values, spacings])
        counts = np.concatenate([self.counts, np.ones(len(spacings), dtype=np.int64)])
        order = np.argsort(values, kind='stable')
        values, counts = values[order], counts[order]
        starts = np.flatnonzero(np.concatenate([[True], values[1:] != values[:-1]]))
        self.values, self.counts = values[starts], np.add.reduceat(counts, starts)

    def median(self) -> float | None:
        """``np.median`` of the spacings (as :func:`.integrity.sample_period_s`: None
        with fewer than two spacings, i.e. fewer than 3 samples)."""
        total = int(self.counts.sum())
        if total < 2:
            return None
        ends = np.cumsum(self.counts)

        def kth(k: int) -> float:
            return float(self.values[int(np.searchsorted(ends, k, side='right'))])
        if total % 2:
            return kth(total // 2)
        return float(np.mean(np.array([kth(total // 2 - 1), kth(total // 2)])))


@dataclass
class StreamedAxis:
    """One cylinder's positions [m] at times [s] from the last sample a step still
    needs, with the spacings seen and the bounds judged on them."""

    t_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    position_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    spacings: _SpacingCounts = field(default_factory=_SpacingCounts)
    last_ns: int | None = None
    first_s: float | None = None
    count: int = 0              # distinct states seen (a resent one counts once)
    # Bounds every judged spacing puts on 5 x the run's period (see the module docs).
    no_gap_max: float = -math.inf
    gap_min: float = math.inf

    def add(self, times_ns: np.ndarray, position_m: np.ndarray) -> None:
        """States in time order: times [ns] on the run's clock, positions [m].

        :raises NotStreamable: a state earlier than one given before.
        """
        if len(times_ns) == 0:
            return
        previous = np.array([] if self.last_ns is None else [self.last_ns], dtype=np.int64)
        joined = np.concatenate([previous, times_ns])
        steps = np.diff(joined)
        if np.any(steps < 0):
            raise NotStreamable('states out of time order')
        keep = np.ones(len(times_ns), dtype=bool)        # a resent state: keep the first
        if len(previous):
            keep[:] = steps != 0
        else:
            keep[1:] = steps != 0
        t_new = times_ns[keep] / 1e9
        self.count += len(t_new)
        if self.last_ns is not None:
            spacing_from = np.array([self.last_ns]) / 1e9   # as the whole run's t_s
        else:
            spacing_from = np.zeros(0)
            self.first_s = float(t_new[0])
        spacing = np.diff(np.concatenate([spacing_from, t_new]))
        self.spacings.add(spacing[spacing > 0])    # as sample_period_s: distinct floats
        self.last_ns = int(times_ns[-1])
        self.t_s = np.concatenate([self.t_s, t_new])
        self.position_m = np.concatenate([self.position_m, position_m[keep]])

    def gaps(self, period_s: float | None) -> list[tuple[float, float]]:
        """The buffer's gaps for ``period_s``, remembering the bounds this sets."""
        spacing = np.diff(self.t_s)
        if period_s is None:
            threshold = math.inf
            where = np.zeros(0, dtype=np.int64)
        else:
            threshold = GAP_PERIODS * period_s
            where = np.flatnonzero(spacing > threshold)
        if len(spacing):
            judged_gap = spacing > threshold
            if np.any(~judged_gap):
                self.no_gap_max = max(self.no_gap_max, float(spacing[~judged_gap].max()))
            if np.any(judged_gap):
                self.gap_min = min(self.gap_min, float(spacing[judged_gap].min()))
        return [(float(self.t_s[i]), float(self.t_s[i + 1])) for i in where]

    def period_holds(self, period_s: float | None) -> bool:
        """The run's period judges every spacing as it was judged while streaming."""
        threshold = math.inf if period_s is None else GAP_PERIODS * period_s
        return self.no_gap_max <= threshold < self.gap_min

    def drop_before(self, t_s: float) -> None:
        """Forget the samples before ``t_s`` (keeping the samples at and after it)."""
        first = int(np.searchsorted(self.t_s, t_s, side='left'))
        self.t_s, self.position_m = self.t_s[first:].copy(), self.position_m[first:].copy()

