"""``pneu analyse`` of a bag, streamed step by step where it can be (ROS-free).

One read of the file, chunk by chunk, into :class:`~.streaming.StreamingAnalysis`,
which keeps one step's positions.  A bag that
cannot be streamed (cut short or without a sound index, states out of time order, a
sample period that moves a gap, see :mod:`.streaming`) is read whole
(:func:`~pneu_twin.bag.read_run`) and analysed as before: the answer is the same
either way (tested), only the memory differs.
"""
from __future__ import annotations

import os

import numpy as np

from pneu_control.contract import (RUN_END_TOPIC, SETPOINT_A_TOPIC, SETPOINT_B_TOPIC,
                                   SETPOINT_TOPIC, STATE_A_TOPIC, STATE_B_TOPIC)

from ..bag.errors import BagError
from ..bag.reader import stream_topics
from ..bag.run_reader import RUN_TOPICS, read_run, setpoint_events
from ..bag.splitter_answers import unrecorded_setpoints
from ..bag.topic_columns import TopicData
from .run_analysis import RunAnalysis, analyse_run
from .step import DEFAULT_BAND
from .streaming import NotStreamable, StreamingAnalysis

_SETPOINT_OF = {SETPOINT_TOPIC: 'total', SETPOINT_A_TOPIC: 'a', SETPOINT_B_TOPIC: 'b'}
_AXIS_OF = {STATE_A_TOPIC: 'a', STATE_B_TOPIC: 'b'}


class _Feed:
    """Gives each batch to the analysis, timed as the whole-bag reader times it: states
    by ``header.stamp`` (``log_time`` for a topic whose stamps are all zero), setpoints
    as :func:`~pneu_twin.bag.run_reader.setpoint_events` dates them."""

    def __init__(self, analysis: StreamingAnalysis) -> None:
        self.analysis = analysis
        self.by_stamp: dict[str, bool] = {}
        self.seen: set[str] = set()
        self.setpoints: dict[str, list[TopicData]] = {topic: [] for topic in _SETPOINT_OF}
        self.end_records: list[dict[str, np.ndarray]] = []    # the plant's, as they come
        self.run_ids: dict[str, str | None] = {}       # per axis, its last state's run id

    def setpoint_data(self, topic: str) -> TopicData | None:
        """Every sample of a setpoint topic fed so far, in one (None: none)."""
        parts = self.setpoints[topic]
        return TopicData.joined(parts) if parts else None

    def __call__(self, topic: str, data: TopicData) -> None:
        if len(data):
            self.seen.add(topic)
        if not len(data):
            return
        if topic == RUN_END_TOPIC:
            self.end_records.append(dict(data.columns))
            return
        if topic in _SETPOINT_OF:
            self.setpoints[topic].append(data)      # a few samples: kept for the check below
            events = setpoint_events(data)
            self.analysis.add_setpoints(_SETPOINT_OF[topic], events.t_s, events.position_m)
            return
        axis = _AXIS_OF[topic]
        self.run_ids[axis] = data.last_frame_id
        stamps = data.columns['stamp_ns']
        stamped = bool(np.any(stamps))
        by_stamp = self.by_stamp.setdefault(topic, stamped)
        if stamped and not by_stamp:
            raise NotStreamable(f'{topic}: stamps start after unstamped states')
        self.analysis.add_states(axis, stamps if by_stamp else data.log_time_ns,
                                 data.columns['position'])


def analyse_bag(path: str | os.PathLike[str], band: float = DEFAULT_BAND) -> RunAnalysis:
    """What ``analyse_run(read_run(path), band)`` gives, in memory that does not grow
    with the bag (for a bag that streams, see the module docs).

    :param path: an ``.mcap`` file or a rosbag2 bag folder.
    :param band: settling band, fraction of each step's size, in (0, 1).
    :raises BagError: as :func:`~pneu_twin.bag.read_run`.
    """
    analysis = StreamingAnalysis(band)
    feed = _Feed(analysis)
    try:
        contents = stream_topics(path, RUN_TOPICS, feed)
        if contents is None:
            raise NotStreamable('the file has no sound index')
        if len(unrecorded_setpoints(*(feed.setpoint_data(t) for t in _SETPOINT_OF)).t_s):
            raise NotStreamable('totals recovered from the splitter\'s answers')
        # The errors of read_run, in its order.
        missing = [t for t in (STATE_A_TOPIC, STATE_B_TOPIC) if t not in feed.seen]
        if missing:
            present = ', '.join(sorted(feed.seen) + list(contents.other_topics)) or 'none'
            raise BagError(f'{path}: no state messages on {" and ".join(missing)} '
                           f'(topics in the bag: {present})')
        if len(analysis.setpoint.t_s) == 0:
            raise BagError(f'{path}: no setpoint on {SETPOINT_TOPIC}, so no step to analyse')
        records = {name: np.concatenate([r[name] for r in feed.end_records])
                   for name in feed.end_records[0]} if feed.end_records else {}
        result = analysis.finish(losses=contents.losses, truncated=contents.truncated,
                                 source=str(path), notes=contents.notes, end_records=records,
                                 run_ids=feed.run_ids)
        if analysis.changes is None or len(analysis.changes.t_s) == 0:
            raise BagError(f'{path}: the setpoint on {SETPOINT_TOPIC} never changes, '
                           'so no step to analyse')
        return result
    except NotStreamable:
        return analyse_run(read_run(path), band)
