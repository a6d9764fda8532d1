"""One sample that reaches several subscriptions of a topic, taken once (ROS-free).

The splitter listens to ``/pneu/setpoint`` through several subscriptions (latched,
ROS-default, best effort: :data:`pneu_control.contract.SETPOINT_INPUT_QOS`), so a
publisher matching more than one of them delivers each sample more than once, and
under load the copies can arrive after later samples.  Remembering only the last
sample is then not enough: 0.1, NaN, (copy of 0.1) would apply 0.1 twice.

A sample is identified by its content key (stamp, frame id, position bits).  It is a
copy when a recent sample with that key came through *another* subscription and not
yet through this one; the same content again on a subscription that already
delivered it is a new sample (a client repeating a setpoint).
"""
from __future__ import annotations

from collections import deque
from collections.abc import Hashable

DEFAULT_MEMORY = 64   # recent samples remembered: far more than can be in flight at once


class SampleCopies:
    """Tells copies of a recent sample (via another subscription) from new samples.

    :param memory: how many recent samples are remembered.
    """

    def __init__(self, memory: int = DEFAULT_MEMORY) -> None:
        self._recent: deque[tuple[Hashable, set[int]]] = deque(maxlen=memory)

    def is_copy(self, key: Hashable, route: int) -> bool:
        """True when ``key`` is a copy; otherwise it is remembered as a new sample.

        :param key: the sample's content key.
        :param route: which subscription delivered it (any stable id).
        """
        for seen, routes in reversed(self._recent):
            if seen == key:
                if route in routes:
                    break            # this subscription had it already: a new sample
                routes.add(route)
                return True
        self._recent.append((key, {route}))
        return False
