"""The per-topic report printed when a recording ends (ROS-free)."""
from __future__ import annotations

from pneu_twin.bag.recording_info import TopicLoss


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
