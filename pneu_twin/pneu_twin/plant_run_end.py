"""The plant's end-of-run record (``/pneu/plant/run_end``, ``pneu_interfaces/msg/RunEnd``).

Losses at the tail of a recording leave no gap: a recorder that missed the last
seconds of a run sees nothing wrong in its sequence numbers or stamps.  The plant knows
what it published, so at its end it says it once, latched (reliable, transient-local):
how many states it published per axis (distinct stamps: state 0, republished at
start-up until answered, counts once), the stamp of the last one, the steps it
integrated without publishing them (real-time overruns), its period, and how the run
ended (``ENDED_DURATION``: ``duration_s`` reached; ``ENDED_STOPPED``: a clean stop).
``pneu analyse`` compares it with the states in the bag
(:mod:`pneu_twin.analysis.tail`).

When: :meth:`RunEndRecord.publish` is called from the plant's ``wrap_up``, after the
spin, before the node is destroyed, in the processes graph and the composed one alike;
both stop the recorder last, so it is still there to take the record.  A run that found
a rival twin on the domain publishes none (its bag is void anyway, and the rival's
recorder must not get it).  Publishing it ends the plant's stepping (its scheduler
stopped, its ``done`` set), so no state follows it.  The publisher waits (bounded)
until the record is acknowledged: a plant process exits right after, and its latched
sample goes with it.

:func:`wait_acked` is the plant's one bounded wait for acknowledgements: of this
record here, of the last states and ``/clock`` ticks in the plant's ``flush``.  Each
caller keeps its bound and the reason for it beside its constant.
"""
from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from rclpy.duration import Duration

from pneu_control.contract import AXES, RUN_END_QOS, RUN_END_TOPIC
from pneu_control.qos import profile
from pneu_control.stamps import set_stamp
from pneu_interfaces.msg import RunEnd

# How long the plant waits for the record's acknowledgement [s]: after its duration
# (nothing else to do), and after a stop signal, whose 4 s watchdog also covers this.
# The record is one small sample published after the flush of the states, so readers
# that acknowledged those are caught up: 2 s is ample, and the wait ends at the ack.
ACK_TIMEOUT_DONE_S = 2.0
ACK_TIMEOUT_STOPPED_S = 1.0


def wait_acked(publishers: Sequence[Any], timeout_s: float) -> bool:
    """Wait until every matched reader of each of ``publishers`` acknowledged all their
    samples, ``timeout_s`` [s] at most for all of them together; True if they all did.

    Ends as soon as the last reader has acknowledged (rmw's ``wait_for_all_acked``
    blocks on the acknowledgement, it does not poll); a publisher without readers
    counts as acknowledged.

    :param publishers: rclpy publishers (reliable: best-effort ones return at once).
    :param timeout_s: the bound of the whole wait [s], >= 0.
    """
    deadline = time.monotonic() + timeout_s
    acked = True
    for publisher in publishers:   # each gets what is left of the common deadline
        left_s = max(0.0, deadline - time.monotonic())
        acked = publisher.wait_for_all_acked(Duration(seconds=left_s)) and acked
    return acked


class RunEndRecord:
    """Counts the states the plant publishes and publishes the end-of-run record.

    :param node: the plant node (an rclpy Node with ``plant``, ``period_ns``,
        ``period_s``, ``run_id``, ``conflict``, ``done`` and ``scheduler``).
    """

    def __init__(self, node: Any) -> None:
        self._publisher = node.create_publisher(RunEnd, RUN_END_TOPIC, profile(RUN_END_QOS))
        self.states = 0                      # distinct stamps published (both axes alike)
        self.last_state_ns: int | None = None
        self._last_state_step = 0
        self.published = False

    def note(self, t_ns: int, step: int) -> None:
        """The plant published both axes' states stamped ``t_ns`` [ns], at ``step``."""
        if t_ns != self.last_state_ns:
            self.states += 1
            self.last_state_ns, self._last_state_step = t_ns, step

    def message(self, node: Any, by_duration: bool) -> RunEnd:
        """The record of the run so far (see the module docstring).

        :param by_duration: the run ended at its ``duration_s`` (else it was stopped).
        """
        msg = RunEnd()
        # the plant time of the last step: the last state's, unless steps were
        # integrated after it without being published
        last_step_ns = (self.last_state_ns or 0) + \
            (node.plant.steps - self._last_state_step) * node.period_ns
        set_stamp(msg.header.stamp, last_step_ns)
        msg.header.frame_id = node.run_id
        for axis in AXES:
            setattr(msg, f'states_{axis}', self.states)
            set_stamp(getattr(msg, f'last_state_{axis}'), self.last_state_ns or 0)
        msg.unpublished_states = int(getattr(node.scheduler, 'unpublished_states', 0))
        msg.period = float(node.period_s)
        msg.ended = RunEnd.ENDED_DURATION if by_duration else RunEnd.ENDED_STOPPED
        return msg

    def publish(self, node: Any) -> None:
        """Publish the record once and wait (bounded) for its acknowledgement; nothing
        after a rival twin was found."""
        if self.published or node.conflict:
            return
        self.published = True
        by_duration = node.done.done()
        # The record is the plant's last word: no step after it.  (A composed graph's
        # executor still dispatched a valve answer to the stopped plant during the
        # recorder's drain, and the plant stepped once more: a state after the record.)
        node.scheduler.stop()
        node.finish()
        self._publisher.publish(self.message(node, by_duration))
        wait_acked([self._publisher], ACK_TIMEOUT_DONE_S if by_duration else ACK_TIMEOUT_STOPPED_S)
