"""A bag of the twin as a :class:`~pneu_twin.run.Run`: which topics, and how their
samples are timed and ordered (ROS-free; :mod:`.reader` decodes the topics).

Time and order: a state's time is its ``header.stamp``, the plant time it was
measured at (exact, even when the recorder took it late or out of order); a state
topic without stamps falls back to ``log_time``.  A setpoint is dated by its
``header.stamp`` when that stamp is set and on the run's clock, i.e. non-zero and not
later than its receipt (``log_time``): ``pneu launch --sim-time`` stamps its setpoint
1 ns, the first instant of the run, where it takes effect in lock-step, however late
the recorder hears of it; otherwise (no stamp, as ``ros2 topic pub`` sends, or a
publisher stamping with another clock) by its receipt.  Samples are sorted by these
times, so the order in the file does not matter.
"""
from __future__ import annotations

import os

import numpy as np

from pneu_control.contract import (RUN_END_TOPIC, SETPOINT_A_TOPIC, SETPOINT_B_TOPIC,
                                   SETPOINT_TOPIC, STATE_A_TOPIC, STATE_B_TOPIC)

from ..run import AxisSeries, Run, SetpointEvents
from .errors import BagError
from .reader import read_topics
from .splitter_answers import merged, recovery_note, unrecorded_setpoints
from .topic_columns import TopicData


def sample_times_ns(data: TopicData) -> np.ndarray:
    """Each state's time [ns]: ``header.stamp``, or ``log_time`` when no stamp is set."""
    stamps = data.columns.get('stamp_ns')
    if stamps is None or not np.any(stamps):
        return data.log_time_ns
    return stamps


def _axis(data: TopicData) -> AxisSeries:
    """One axis's states sorted by :func:`sample_times_ns`, one sample per instant (a
    repeated stamp is the same state resent: the first in the file is kept)."""
    times = sample_times_ns(data)
    order = np.argsort(times, kind='stable')
    if np.all(order[1:] > order[:-1]):
        order = slice(None)          # already in order: no copies
    times = times[order]
    keep = np.ones(len(times), dtype=bool)
    keep[1:] = times[1:] != times[:-1]
    if keep.all():
        keep = slice(None)
    c = data.columns

    def pick(name: str) -> np.ndarray:
        return c[name][order][keep]
    return AxisSeries(t_s=times[keep] / 1e9, position_m=pick('position'),
                      velocity_m_s=pick('velocity'), pressure_cap_pa=pick('pressure_cap'),
                      pressure_rod_pa=pick('pressure_rod'))


def setpoint_events(data: TopicData | None) -> SetpointEvents:
    """Setpoint events sorted by time [s], each at its ``header.stamp`` if that is on the
    run's clock (non-zero and not after its receipt), else at its receipt (``log_time``).

    :param data: the decoded setpoint topic; None: the topic is not in the bag.
    """
    if data is None:
        return SetpointEvents.empty()
    received = data.log_time_ns
    stamps = data.columns.get('stamp_ns')
    on_run_clock = (stamps > 0) & (stamps <= received) if stamps is not None else None
    times = received if stamps is None else np.where(on_run_clock, stamps, received)
    order = np.argsort(times, kind='stable')
    return SetpointEvents(t_s=times[order] / 1e9, position_m=data.columns['position'][order])


RUN_TOPICS = (SETPOINT_TOPIC, SETPOINT_A_TOPIC, SETPOINT_B_TOPIC, STATE_A_TOPIC, STATE_B_TOPIC,
              RUN_END_TOPIC)


def end_records(data: TopicData | None) -> dict[str, np.ndarray]:
    """The plant's end-of-run records (RunEnd columns); empty when the bag has none."""
    return {} if data is None else dict(data.columns)


def read_run(path: str | os.PathLike[str]) -> Run:
    """Read a bag of the twin as a :class:`~pneu_twin.run.Run`.

    States are timed by ``header.stamp`` (``log_time`` when a topic has no stamps),
    setpoints by ``header.stamp`` when it is on the run's clock, else by ``log_time``
    (their receipt; see :func:`setpoint_events`), in seconds of the run's clock (sim
    time in sim-time runs); samples sorted by time.  A total setpoint the splitter
    answered but the bag lacks is taken from its answers, with a note
    (:mod:`.splitter_answers`).

    :param path: an ``.mcap`` file or a rosbag2 bag folder.
    :raises BagError: not an MCAP file; no messages on ``/pneu/a/state`` or
        ``/pneu/b/state``; no setpoint change on ``/pneu/setpoint`` (see
        :meth:`~pneu_twin.run.Run.setpoint_changes`); and the cases of
        :func:`read_topics`.  A file cut short is not an error: the run has
        ``truncated=True``.
    """
    contents = read_topics(path, RUN_TOPICS)
    cut = ' (the file is truncated)' if contents.truncated else ''
    missing = [t for t in (STATE_A_TOPIC, STATE_B_TOPIC) if t not in contents.topics]
    if missing:
        present = ', '.join(sorted(contents.topics) + list(contents.other_topics)) or 'none'
        raise BagError(f'{path}: no state messages on {" and ".join(missing)}{cut} '
                       f'(topics in the bag: {present})')
    total, a, b = (contents.topics.get(t) for t in (SETPOINT_TOPIC, SETPOINT_A_TOPIC,
                                                     SETPOINT_B_TOPIC))
    setpoint, notes = setpoint_events(total), contents.notes
    recovered = unrecorded_setpoints(total, a, b)
    if len(recovered.t_s):       # a client that left before the recorder matched it
        setpoint, notes = merged(setpoint, recovered), (*notes, recovery_note(recovered))
    run = Run(a=_axis(contents.topics[STATE_A_TOPIC]), b=_axis(contents.topics[STATE_B_TOPIC]),
              setpoint=setpoint, setpoint_a=setpoint_events(a), setpoint_b=setpoint_events(b),
              truncated=contents.truncated, source=str(path), notes=notes,
              losses=contents.losses,
              end_records=end_records(contents.topics.get(RUN_END_TOPIC)),
              run_ids={'a': contents.topics[STATE_A_TOPIC].last_frame_id,
                       'b': contents.topics[STATE_B_TOPIC].last_frame_id})
    if len(run.setpoint.t_s) == 0:
        raise BagError(f'{path}: no setpoint on {SETPOINT_TOPIC}{cut}, so no step to analyse')
    if len(run.setpoint_changes().t_s) == 0:
        raise BagError(f'{path}: the setpoint on {SETPOINT_TOPIC} never changes{cut}, '
                       'so no step to analyse')
    return run

