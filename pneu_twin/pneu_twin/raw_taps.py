"""Raw taps on the twin's topics: subscriptions that no executor spins, emptied on demand.

What the recorder and the live view share (and the recorder's :func:`drain` of them at
the stop).  A tap is a raw subscription (``raw=True``:
the CDR bytes as DDS delivered them, never deserialized) on a node that is added to no
executor, so no callback ever runs for it; its owner takes every sample waiting in
its reader history (``take_message`` in a loop) from a timer.  Why:

- one take per waiting sample, not one executor round (wait-set build) per message:
  rclpy's SingleThreadedExecutor rebuilds its wait set for every callback, which capped
  a recorder at about 1,300 msg/s on a loaded core;
- the message info (publication sequence number, source and receive times) comes
  with each take; rclpy 7.1.6's EventsExecutor fails (``SystemError: null argument to
  internal routine``) on a subscription callback that asks for it, so with taps every
  node runs on the same EventsExecutor (:func:`pneu_control.runtime.run`).

The message classes are the contract's types, imported explicitly.
"""
from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock

from pneu_control.contract import (CLOCK_TYPE, CYLINDER_STATE_TYPE, RUN_END_TYPE, SETPOINT_TYPE,
                                   TOPICS_BY_NAME, VALVE_COMMAND_TYPE)
from pneu_control.runtime import StopSignals
from pneu_interfaces.msg import CylinderState, RunEnd, Setpoint, ValveCommand

DRAIN_QUIET_S = 0.2      # no message for this long: the backlog is taken [s]
DRAIN_LATE_S = 0.2       # received this long after the stop: past the backlog [s]
DRAIN_MAX_S = 30.0       # never drain longer than this [s]

MESSAGE_CLASSES: dict[str, type] = {SETPOINT_TYPE: Setpoint, CYLINDER_STATE_TYPE: CylinderState,
                                    VALVE_COMMAND_TYPE: ValveCommand, CLOCK_TYPE: Clock,
                                    RUN_END_TYPE: RunEnd}


def message_class(msgtype: str) -> type:
    """The generated Python class of a twin message type (``pkg/msg/Type``)."""
    return MESSAGE_CLASSES[msgtype]


def taps_node(owner: Node, name: str) -> Node:
    """The node that holds ``owner``'s taps: same context, never spun, named apart from
    a launcher's ``__node`` remap (its own arguments only)."""
    return Node(name, context=owner.context, use_global_arguments=False,
                enable_rosout=False, start_parameter_services=False)


def tap(node: Node, topic: str, profiles: Sequence[QoSProfile]) -> list:
    """One raw subscription of twin ``topic`` per profile (a publisher matching only some
    of several profiles is by design, so rclpy's "incompatible QoS" warning is off)."""
    quiet = SubscriptionEventCallbacks(incompatible_qos=lambda _event: None) \
        if len(profiles) > 1 else None
    cls = message_class(TOPICS_BY_NAME[topic].msgtype)
    return [node.create_subscription(cls, topic, lambda _data: None, qos, raw=True,
                                     event_callbacks=quiet)
            for qos in profiles]


def take_waiting(subscription, limit: int) -> list[tuple[bytes, dict[str, int]]]:
    """The samples waiting on ``subscription``, oldest first, at most ``limit``.

    :returns: (CDR bytes, message info) per sample.
    """
    taken = []
    handle = subscription.handle
    with handle:
        for _ in range(limit):
            sample = handle.take_message(subscription.msg_type, True)
            if sample is None:
                break
            taken.append(sample)
    return taken


def drain(node: Any, executor: Executor, stop: StopSignals) -> None:
    """Take what DDS had received, or had in flight, when the stop was asked for: spin
    ``node`` (a recorder: its ``ledger`` counts what its taps take) on ``executor``.

    Ends after ``DRAIN_QUIET_S`` without a message (a graph that has stopped), at a
    message received more than ``DRAIN_LATE_S`` after the request (a graph still
    running: the backlog and what was in flight are in), at a second signal, or
    after ``DRAIN_MAX_S``.
    """
    deadline = time.monotonic() + DRAIN_MAX_S
    late_ns = (stop.at_ns or time.time_ns()) + int(DRAIN_LATE_S * 1e9)
    last_taken_at = time.monotonic()
    while stop.count < 2 and time.monotonic() < deadline:
        taken = node.ledger.taken
        executor.spin_once(timeout_sec=DRAIN_QUIET_S)   # may run the flush timer instead
        now = time.monotonic()
        if node.ledger.taken != taken:
            last_taken_at = now
            if node.ledger.last_received_ns > late_ns:
                return
        elif now - last_taken_at >= DRAIN_QUIET_S:
            return
