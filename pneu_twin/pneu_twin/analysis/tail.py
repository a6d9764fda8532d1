"""Is the tail of a recording there?  The plant's end-of-run record against the states
in the bag (ROS-free, pure: columns in, a :class:`TailCheck` out).

States lost after the last one a recorder received leave no gap in its sequence
numbers or stamps, so its loss counts cannot see them.  The plant says at its end what
it published (``/pneu/plant/run_end``, :mod:`pneu_twin.plant_run_end`): per axis the
number of states and the stamp of the last one.  Three answers, one per bag:

- ``complete``: the last state the plant published is in the bag, on both axes;
- ``incomplete``: it is not; ``missing_after_last`` states per axis are missing and
  the figures cover the run only up to ``covered_until_s``.  The count is exact with
  the recorder's loss counts (published - in the bag - counted lost: a counted loss is
  a sequence gap, before the last received state); without them it is said as "at
  most": the stamps after the last recorded one at the plant's period (real-time
  overruns may have left some unpublished), and no more than the states not in the
  bag;
- ``not verifiable``: no end-of-run record (a run killed, an old bag, a plant that
  does not publish one, like a real rig), none of the run the last states are of, or
  one that does not describe these states (a recorded state later than its last one).

Which record: the plant's run id is the ``header.frame_id`` of its states and of its
record.  When the bag's last states carry one, only a record of that run describes
them (a recording that spans two runs holds two records, and a sim-time run's stamps
restart at zero, so the latest stamp need not be the last run's); the latest of those
by stamp is used.  Without run ids (old bags, states without one) it is the latest
record by stamp, checked against the states' counts and stamps as above.

How the figures behave on an incomplete tail (:func:`cut_figures`): the last step ends
at the last recorded state, not at the run's end, so what is judged against the end
of the step is not known: settling time (and whether it settled), final value,
steady-state error, peak and overshoot (a later peak may be missing) are refused,
each with the reason; the rise time, a first crossing inside the data, stays.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pneu_control.contract import STATE_A_TOPIC, STATE_B_TOPIC

from .step import StepFigures

COMPLETE, INCOMPLETE, NOT_VERIFIABLE = 'complete', 'incomplete', 'not verifiable'
ENDED = {1: 'duration reached', 2: 'stopped'}      # RunEnd.ENDED_* (pneu_interfaces)
AXES = ('a', 'b')


@dataclass(frozen=True)
class TailCheck:
    """What a bag says about the end of its run.

    :param status: :data:`COMPLETE`, :data:`INCOMPLETE` or :data:`NOT_VERIFIABLE`.
    :param line: the one line to show the user.
    :param published: states the plant published per axis (None without a record).
    :param recorded: states in the bag per axis (distinct stamps).
    :param missing_after_last: per axis, published states after the last recorded one.
    :param last_published_s: the plant's last state [s] (its stamp).
    :param covered_until_s: the earlier of the two axes' last recorded states [s] (what
        the figures cover); None when an axis has none.
    :param ended: how the plant's run ended (``duration reached``, ``stopped``).
    :param missing_exact: ``missing_after_last`` is exact (False: an upper bound).
    """

    status: str
    line: str
    published: dict[str, int] | None = None
    recorded: dict[str, int] | None = None
    missing_after_last: dict[str, int] | None = None
    last_published_s: float | None = None
    covered_until_s: float | None = None
    ended: str | None = None
    missing_exact: bool = True

    def to_dict(self) -> dict[str, Any]:
        return {'status': self.status, 'line': self.line, 'published': self.published,
                'recorded': self.recorded, 'missing_after_last': self.missing_after_last,
                'last_published_s': self.last_published_s,
                'covered_until_s': self.covered_until_s, 'ended': self.ended,
                'missing_exact': self.missing_exact}


def _chosen_record(records: Mapping[str, np.ndarray],
                   run_ids: Mapping[str, str | None] | None) -> tuple[int | None, str]:
    """(the record to use, the rule that chose it) or (None, why none); module docstring,
    "Which record"."""
    stamps = np.asarray(records['stamp_ns'])
    ids = {run_ids[axis] for axis in AXES} if run_ids else set()
    if 'run_id' not in records or not all(ids) or not ids:
        return int(np.argmax(stamps)), 'the latest'
    if len(ids) > 1:
        return None, (f'tail not verifiable: A\'s last state is of plant run {run_ids["a"]}, '
                      f'B\'s of run {run_ids["b"]}')
    (run,) = ids
    mine = np.flatnonzero(np.asarray(records['run_id']) == run)
    if len(mine) == 0:
        theirs = ', '.join(sorted({str(r) or "(none)" for r in records['run_id']}))
        return None, (f'tail not verifiable: no end-of-run record of plant run {run}, '
                      f'the run of the last states (the bag\'s {len(stamps)} are of run '
                      f'{theirs})')
    return int(mine[np.argmax(stamps[mine])]), 'the latest of this run'


def check_tail(records: Mapping[str, np.ndarray], recorded: Mapping[str, tuple[int, float | None]],
               origin_s: float = 0.0, lost: Mapping[str, int | None] | None = None,
               run_ids: Mapping[str, str | None] | None = None) -> TailCheck:
    """Compare the plant's end-of-run record with the states of a bag.

    :param records: the bag's RunEnd columns (:data:`pneu_twin.bag.cdr.COLUMNS`, and
        ``run_id``), one entry per record, possibly none; which is used: module docstring.
    :param recorded: per axis (``'a'``, ``'b'``): (distinct states in the bag, the last
        one's time [s] or None).
    :param origin_s: subtracted from times shown (the start of a wall-clock bag).
    :param lost: per axis, the states the recorder counted lost (sequence gaps, all
        before its last state), None where unknown: with it the tail count is exact.
    :param run_ids: per axis, the run id (``header.frame_id``) of the last state in the
        bag; None (or empty ids): not known, the record is chosen by stamp.
    """
    counts = {axis: int(recorded[axis][0]) for axis in AXES}
    stamps = np.asarray(records.get('stamp_ns', np.zeros(0)))
    if len(stamps) == 0:
        return TailCheck(NOT_VERIFIABLE, 'tail not verifiable: no end-of-run record (a run '
                         'killed, an old bag, or a plant that does not publish one, like a '
                         'real rig)', recorded=counts)
    k, rule = _chosen_record(records, run_ids)
    if k is None:
        return TailCheck(NOT_VERIFIABLE, rule, recorded=counts)
    several = (f' [{len(stamps)} end-of-run records in the bag: {rule} is used]'
               if len(stamps) > 1 else '')
    period_s = float(records['period'][k])
    ended = ENDED.get(int(records['ended'][k]), f'ended code {int(records["ended"][k])}')
    published = {axis: int(records[f'states_{axis}'][k]) for axis in AXES}
    last_pub = {axis: int(records[f'last_state_{axis}_ns'][k]) / 1e9 for axis in AXES}
    ends = [recorded[axis][1] for axis in AXES]
    base = dict(published=published, recorded=counts, ended=ended,
                last_published_s=max(last_pub.values()),
                covered_until_s=None if None in ends else min(ends))
    missing: dict[str, int] = {}
    bound = False            # a count is an upper bound, not exact
    for axis in AXES:
        n, last = recorded[axis]
        if published[axis] == 0:
            missing[axis] = 0
            continue
        if last is None or not period_s > 0:
            missing[axis] = published[axis]
            continue
        behind = int(round((last_pub[axis] - last) / period_s))
        if behind < 0 or (behind > 0 and n >= published[axis]):
            return TailCheck(NOT_VERIFIABLE, f'tail not verifiable: the end-of-run record '
                             f'({published[axis]} states, the last at t = '
                             f'{last_pub[axis] - origin_s:.3f} s) does not describe '
                             f'{axis.upper()}\'s {n} states in the bag, the last at t = '
                             f'{last - origin_s:.3f} s (a record of another run?){several}', **base)
        # exact: the published states neither in the bag nor counted lost (a sequence gap
        # lies before the last received state); else a bound: the stamps after the last
        # recorded one at the plant's period, and no more than the states not in the bag
        exact = None if (lost or {}).get(axis) is None else published[axis] - n - lost[axis]
        if exact is not None and 0 < exact <= behind:
            missing[axis] = exact
        else:
            missing[axis] = min(behind, published[axis] - n)
            bound = bound or behind > 0
    if not any(missing.values()):
        n_pub = published['a'] if published['a'] == published['b'] else published
        short = {axis: published[axis] - counts[axis] for axis in AXES
                 if counts[axis] < published[axis]}
        rest = (f'all {n_pub} in the bag' if not short else
                'the last in the bag, ' + ', '.join(
                    f'{axis.upper()} {m} before it missing' for axis, m in short.items())
                + ' (see the losses)')
        return TailCheck(COMPLETE, f'tail complete: the plant published {n_pub} states per '
                         f'axis ({ended}), {rest}{several}', missing_after_last=missing,
                         **base)
    covered = base['covered_until_s'] or 0.0
    most = max(missing.values())
    per_axis = '' if missing['a'] == missing['b'] else \
        ' (' + ', '.join(f'{axis.upper()} {missing[axis]}' for axis in AXES) + ')'
    return TailCheck(INCOMPLETE, f'tail incomplete: {"at most " if bound else ""}{most} '
                     'states published after the last '
                     f'recorded one are missing{per_axis} (the figures cover the run only up '
                     f'to t = {covered - origin_s:.3f} s of '
                     f'{base["last_published_s"] - origin_s:.3f} s){several}',
                     missing_after_last=missing, missing_exact=not bound, **base)


def cut_figures(figures: StepFigures, tail: TailCheck, origin_s: float = 0.0) -> StepFigures:
    """The figures of a step that ends where the recording stopped short of the run's
    end: those judged against the end of the step refused (module docstring).

    :param origin_s: subtracted from times shown (the start of a wall-clock bag).
    """
    why = (f'the recording misses the run\'s last states (after t = '
           f'{(tail.covered_until_s or 0.0) - origin_s:.3f} s): the step\'s end is not in '
           'the bag')
    refused = [name for name, value in (('settling time', figures.settling_time_s),
                                        ('final value', figures.final_m),
                                        ('steady-state error', figures.steady_state_error_m),
                                        ('peak and overshoot', figures.peak_m))
               if value is not None]
    return replace(figures, settling_time_s=None, settled=None, final_m=None,
                   steady_state_error_m=None, peak_m=None, overshoot_pct=None,
                   unknown=(*figures.unknown, *(f'{name}: {why}' for name in refused)))


def recorded_ends(t_a_s: np.ndarray, t_b_s: np.ndarray) -> dict[str, tuple[int, float | None]]:
    """(distinct states, the last one's time [s] or None) per axis, from sorted times."""
    return {axis: (len(t), float(t[-1]) if len(t) else None)
            for axis, t in (('a', t_a_s), ('b', t_b_s))}


def with_tail(analysis: Any, records: Mapping[str, np.ndarray] | None,
              recorded: Mapping[str, tuple[int, float | None]],
              run_ids: Mapping[str, str | None] | None = None) -> Any:
    """``analysis`` (a :class:`~.run_analysis.RunAnalysis`) with its tail check; on an
    incomplete tail its last step's figures cut (:func:`cut_figures`) and warned.

    :param records: the bag's RunEnd columns; None: not a recording (unchanged).
    :param run_ids: per axis, the run id of the bag's last state (:func:`check_tail`).
    """
    if records is None:
        return analysis
    origin = analysis.origin_s if analysis.wall_clock else 0.0
    losses = analysis.losses or {}
    lost = {axis: getattr(losses.get(topic), 'lost', None)
            for axis, topic in (('a', STATE_A_TOPIC), ('b', STATE_B_TOPIC))}
    tail = check_tail(records, recorded, origin, lost, run_ids)
    steps = analysis.steps
    if tail.status == INCOMPLETE and steps:
        last = steps[-1]
        steps = (*steps[:-1], replace(
            last, total=cut_figures(last.total, tail, origin),
            a=cut_figures(last.a, tail, origin), b=cut_figures(last.b, tail, origin),
            warnings=(tail.line, *last.warnings,
                      *(f'{label} {reason}' for label, figures in
                        (('X', last.total), ('A', last.a), ('B', last.b))
                        for reason in cut_figures(figures, tail, origin).unknown
                        if reason not in figures.unknown))))
    return replace(analysis, steps=steps, tail=tail)
