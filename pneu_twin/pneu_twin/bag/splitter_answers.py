"""Total setpoints a bag lacks, recovered from the splitter's answers (ROS-free).

A latched publisher delivers its setpoint only while it lives: ``pneu setpoint``
leaves once the splitter has applied it and every reader it discovered has
acknowledged it, within a bound.  On a loaded machine a recorder can be discovered
after the command has left, so the bag may hold no ``/pneu/setpoint`` sample for a
step that was made.  The splitter's answer is in the bag all the same: it publishes
both cylinder setpoints with the total's own header stamp (its acknowledgement) from
latched publishers that live as long as the splitter, so a late recorder still gets
them.  A pair on ``/pneu/a/setpoint`` and ``/pneu/b/setpoint`` with one non-zero
stamp is a total the splitter applied, X = x_a + x_b.

Only a bag whose totals are all stamped can be checked this way: the splitter stamps
an unstamped total (``ros2 topic pub``) with its own clock, so its answer cannot be
paired with it; such a bag is taken as it is.
"""
from __future__ import annotations

import numpy as np

from pneu_control.contract import SETPOINT_A_TOPIC, SETPOINT_B_TOPIC, SETPOINT_TOPIC

from ..run import SetpointEvents
from .topic_columns import TopicData


def answered_setpoints(a: TopicData | None,
                       b: TopicData | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The totals the splitter applied, from its answers.

    :param a: the bag's ``/pneu/a/setpoint`` samples (None: not in the bag).
    :param b: the bag's ``/pneu/b/setpoint`` samples.
    :returns: (header stamp [ns], time [ns], X [m]) per answered total; the time is the
        stamp when on the run's clock (not after A's receipt), else A's receipt, as
        :func:`~pneu_twin.bag.run_reader.setpoint_events` dates a setpoint.
    """
    if a is None or b is None or not len(a) or not len(b):
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    stamps, index_a, index_b = np.intersect1d(a.columns['stamp_ns'], b.columns['stamp_ns'],
                                              return_indices=True)
    stamped = stamps > 0
    stamps, index_a, index_b = stamps[stamped], index_a[stamped], index_b[stamped]
    received = a.log_time_ns[index_a]
    times = np.where(stamps <= received, stamps, received)
    totals = a.columns['position'][index_a] + b.columns['position'][index_b]
    return stamps, times, totals


def unrecorded_setpoints(total: TopicData | None, a: TopicData | None,
                         b: TopicData | None) -> SetpointEvents:
    """Totals the splitter answered whose ``/pneu/setpoint`` sample is not in the bag.

    :param total: the bag's ``/pneu/setpoint`` samples (None: not in the bag).
    :returns: those totals, sorted by time [s]; empty when every answer has its total,
        or when an unstamped total makes the pairing impossible.
    """
    stamps, times, totals = answered_setpoints(a, b)
    if total is not None and len(total):
        recorded = total.columns['stamp_ns']
        if not np.all(recorded > 0):
            return SetpointEvents.empty()
        absent = ~np.isin(stamps, recorded)
        times, totals = times[absent], totals[absent]
    order = np.argsort(times, kind='stable')
    return SetpointEvents(t_s=times[order] / 1e9, position_m=totals[order])


def merged(recorded: SetpointEvents, recovered: SetpointEvents) -> SetpointEvents:
    """Both sets of events in one, sorted by time (recorded first at equal times)."""
    times = np.concatenate([recorded.t_s, recovered.t_s])
    positions = np.concatenate([recorded.position_m, recovered.position_m])
    order = np.argsort(times, kind='stable')
    return SetpointEvents(t_s=times[order], position_m=positions[order])


def recovery_note(recovered: SetpointEvents) -> str:
    """The line that tells the user where these setpoints came from."""
    at = ', '.join(f'{t:.6f}' for t in recovered.t_s[:5]) + (', ...' if len(recovered.t_s) > 5
                                                              else '')
    return (f'{SETPOINT_TOPIC}: {len(recovered.t_s)} setpoint(s) the splitter applied are not '
            f'in the bag (the publisher left before the recorder had them); taken from the '
            f'splitter\'s answers on {SETPOINT_A_TOPIC} + {SETPOINT_B_TOPIC} (same header stamp, '
            f'X = x_a + x_b) at t = {at} s')
