"""What a recorder does with the samples it takes, before they are written (ROS-free).

Per topic: the delivery count (:class:`~.delivery.TopicDelivery`: sequence gaps,
duplicates from a second subscription dropped), the header stamps of periodic streams
(:class:`~.delivery.StampGaps`), the log and publish times.  A take hands over one
subscription's waiting samples at once (:meth:`TakeLedger.batch`); the per-message
work is list comprehensions and C iterators, no Python call per message, because in a
composed graph the recorder's interpreter time is the graph's.  :meth:`TakeLedger.one`
is the same for one sample, the path before batching (kept as the baseline of
``benchmarks/bench_recorder.py``, and tested to give the same bag).

A sample is ``(CDR bytes, message info)``, the info as rclpy's ``take_message`` gives it
(``source_timestamp``, ``received_timestamp``, ``publication_sequence_number`` [ns, ns, 1]).
"""
from __future__ import annotations

import time
from collections.abc import Iterable

from pneu_control.stamps import raw_stamp_ns

from .delivery import StampGaps, TopicDelivery

Sample = tuple[bytes, dict[str, int]]
# (payloads, log times [ns] (or one for all), publish times [ns]) to write
Batch = tuple[list[bytes], 'list[int] | int', list[int]]

SOURCE = 'source_timestamp'
RECEIVED = 'received_timestamp'
SEQUENCE = 'publication_sequence_number'
_time_ns = time.time_ns


class TakeLedger:
    """Counts of what was taken, per topic.

    :param dedup_topics: topics subscribed more than once (duplicates to drop).
    :param periodic_topics: topics with one sample per period (header stamps checked).
    :param topics: every recorded topic.
    """

    def __init__(self, topics: Iterable[str], dedup_topics: Iterable[str] = (),
                 periodic_topics: Iterable[str] = ()) -> None:
        dedup = set(dedup_topics)
        self.delivery = {t: TopicDelivery(dedup=t in dedup) for t in topics}
        self.stamp_gaps = {t: StampGaps() for t in periodic_topics}
        self.taken = 0                 # samples taken from DDS so far
        self.last_received_ns = 0      # DDS receive time of the last one [ns, wall clock]

    def batch(self, topic: str, samples: list[Sample], sim_now_ns: int | None) -> Batch | None:
        """One subscription's samples, in the order taken: counted, duplicates dropped.

        :param sim_now_ns: the log time of them all [ns] when the recorder's clock
            follows ``/clock``; None: each gets the system clock when counted.
        :returns: what to write, or None when nothing is left (all duplicates).
        """
        infos = [info for _data, info in samples]
        payloads = [data for data, _info in samples]
        if sim_now_ns is None:
            log_times: list[int] | int = [_time_ns() for _ in infos]
            sources = [info.get(SOURCE, t) for info, t in zip(infos, log_times)]
        else:
            log_times = sim_now_ns
            sources = [info.get(SOURCE, sim_now_ns) for info in infos]
        self.taken += len(infos)
        self.last_received_ns = infos[-1].get(RECEIVED) or _time_ns()
        kept = self.delivery[topic].accept_batch([info.get(SEQUENCE, 0) for info in infos],
                                                 sources, payloads)
        if kept is not None:
            if not kept:
                return None
            payloads = [payloads[i] for i in kept]
            sources = [sources[i] for i in kept]
            if not isinstance(log_times, int):
                log_times = [log_times[i] for i in kept]
        gaps = self.stamp_gaps.get(topic)
        if gaps is not None:
            gaps.add_payloads(payloads)
        return payloads, log_times, sources

    def one(self, topic: str, data: bytes, info: dict[str, int], log_time_ns: int) -> int | None:
        """One sample (the baseline path).

        :returns: its publish time [ns], or None for a duplicate to drop.
        """
        source_ns = info.get(SOURCE, log_time_ns)
        self.taken += 1
        self.last_received_ns = info.get(RECEIVED) or _time_ns()
        if not self.delivery[topic].accept(info.get(SEQUENCE, 0), source_ns, data):
            return None
        gaps = self.stamp_gaps.get(topic)
        if gaps is not None and len(data) >= 12:
            gaps.add(raw_stamp_ns(data))
        return source_ns
