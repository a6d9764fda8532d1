"""Raw taps on the twin's topics: subscriptions that no executor spins, emptied on demand.

What the recorder and the live view share.  A tap is a raw subscription (``raw=True``:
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

from collections.abc import Sequence

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock

from pneu_control.contract import (CLOCK_TYPE, CYLINDER_STATE_TYPE, RUN_END_TYPE, SETPOINT_TYPE,
                                   TOPICS_BY_NAME, VALVE_COMMAND_TYPE)
from pneu_interfaces.msg import CylinderState, RunEnd, Setpoint, ValveCommand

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
