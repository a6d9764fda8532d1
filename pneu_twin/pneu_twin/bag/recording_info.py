"""What the recorder knows about its own losses, as an MCAP metadata record (ROS-free).

The recorder writes one metadata record named :data:`RECORDING_METADATA` when it
closes a file: per topic the messages it received and the messages it knows were
lost on the way, and how that was measured.  The reader gives them to the analysis.
A bag without the record (``ros2 bag record``, other tools, a recording killed before
it closed) has *unknown* losses, never zero.

Layout (MCAP metadata is a string -> string map): ``format`` = ``"1"``, ``topics`` =
a JSON object ``{topic: {"received": int, "lost": int | null, "method": str}}``,
``recorder`` = who wrote it.
"""
from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

RECORDING_METADATA = 'pneu_twin.recording'
FORMAT = '1'

# How a count of lost messages was obtained (the ``method`` field).
BY_SEQUENCE = 'publication sequence numbers'
BY_SEQUENCE_SEVERAL = ('unknown: several publishers share the topic and rmw gives no '
                       'publisher id, so their sequence numbers cannot be told apart')
NO_SEQUENCE = 'unknown: the middleware gave no publication sequence numbers'


@dataclass(frozen=True)
class TopicLoss:
    """One topic's delivery as the recorder saw it.

    :param received: messages the recorder received (and wrote).
    :param lost: messages published but never received (gaps in a publisher's
        sequence numbers), counted from the first one received; None when unknown.
    :param method: how ``lost`` was measured (one of the constants of this module,
        or free text).
    """

    received: int
    lost: int | None
    method: str

    def to_dict(self) -> dict[str, object]:
        return {'received': self.received, 'lost': self.lost, 'method': self.method}


def encode_recording(topics: Mapping[str, TopicLoss], recorder: str) -> dict[str, str]:
    """The metadata record's map for ``topics``."""
    return {'format': FORMAT, 'recorder': recorder,
            'topics': json.dumps({t: loss.to_dict() for t, loss in topics.items()},
                                 sort_keys=True)}


def decode_recording(metadata: Mapping[str, str]) -> dict[str, TopicLoss]:
    """Per-topic losses from a metadata record's map.

    :raises ValueError: when the map is not of this layout.
    """
    if metadata.get('format') != FORMAT:
        raise ValueError(f'{RECORDING_METADATA}: format {metadata.get("format")!r}, '
                         f'this reader knows {FORMAT!r}')
    raw = json.loads(metadata['topics'])
    out = {}
    for topic, entry in raw.items():
        lost = entry.get('lost')
        out[str(topic)] = TopicLoss(received=int(entry['received']),
                                    lost=None if lost is None else int(lost),
                                    method=str(entry.get('method', '')))
    return out


def merge_recordings(parts: Iterable[Mapping[str, TopicLoss]]) -> dict[str, TopicLoss]:
    """Several files of one bag (a rosbag2 folder): counts added, unknown stays unknown."""
    merged: dict[str, TopicLoss] = {}
    for part in parts:
        for topic, loss in part.items():
            if topic not in merged:
                merged[topic] = loss
                continue
            before = merged[topic]
            lost = None if before.lost is None or loss.lost is None else before.lost + loss.lost
            method = before.method if before.method == loss.method else \
                f'{before.method}; {loss.method}'
            merged[topic] = TopicLoss(before.received + loss.received, lost, method)
    return merged
