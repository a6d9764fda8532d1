"""What a recording says about itself: its publishers' QoS for the bag metadata, and the
per-topic report printed when it ends (no ROS import: rclpy profiles are read by attribute)."""
from __future__ import annotations

from typing import Any

from pneu_twin.bag.recording_info import TopicLoss
from pneu_twin.bag.schemas import OfferedQos


def offered_qos(qos: Any) -> OfferedQos:
    """A publisher's QoS (an rclpy ``QoSProfile`` from graph introspection) as the bag
    metadata records it."""
    return OfferedQos(
        history=qos.history.name.lower(), depth=int(qos.depth),
        reliability=qos.reliability.name.lower(),
        durability=qos.durability.name.lower(),
        deadline_ns=qos.deadline.nanoseconds, lifespan_ns=qos.lifespan.nanoseconds,
        liveliness=qos.liveliness.name.lower(),
        liveliness_lease_duration_ns=qos.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions))


def format_counts(counts: dict[str, int], losses: dict[str, TopicLoss] | None = None,
                  stamp_missing: dict[str, int | None] | None = None) -> str:
    """The per-topic report printed when a recording ends: messages written, lost by
    sequence numbers (or why unknown), and missing by header stamps."""
    width = max((len(topic) for topic in counts), default=5)
    lines = []
    for topic, count in counts.items():
        line = f'{topic:<{width}}  {count:>9} messages'
        loss = (losses or {}).get(topic)
        if loss is not None:
            line += (f', lost: {loss.method}' if loss.lost is None
                     else f', {loss.lost} lost (publication sequence numbers)')
        missing = (stamp_missing or {}).get(topic)
        if missing is not None:
            line += f', {missing} missing by header stamps'
        lines.append(line)
    lines.append(f'{"total":<{width}}  {sum(counts.values()):>9} messages')
    return '\n'.join(lines)
