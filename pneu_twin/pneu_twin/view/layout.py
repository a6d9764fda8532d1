"""The topics and message fields a Foxglove layout file uses, ROS-free.

A layout as the Foxglove app exports and imports it (``configById``: panel id ->
its settings; ``layout``: the arrangement).  Topics appear as message paths in plot
series (``/pneu/a/state.position``), as the raw-messages panel's ``topicPath`` and
as the publish panel's ``topicName``.  The tests hold the shipped layout to the
view's channels and to the recorded bags through :func:`layout_references`.
"""
from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

LAYOUT_FILE = Path(__file__).resolve().parent / 'pneu-twin.layout.json'


def split_message_path(path: str) -> tuple[str, str]:
    """``/topic.field.sub`` -> (``/topic``, ``field.sub``); the field is '' for a bare topic.

    Only the plain form of Foxglove's message paths (no quoted topics, no filters).
    """
    if not path.startswith('/'):
        raise ValueError(f'message path {path!r} must start with a topic name (/...)')
    topic, _, field = path.partition('.')
    return topic, field


def layout_references(layout: Mapping) -> dict[str, set[str]]:
    """Topic -> message fields (``''`` for the whole message) the layout's panels use."""
    refs: dict[str, set[str]] = {}

    def add(path: str) -> None:
        topic, field = split_message_path(path)
        refs.setdefault(topic, set()).add(field)

    for config in layout.get('configById', {}).values():
        for series in config.get('paths', []):
            add(series['value'])
        for key in ('topicPath', 'topicName'):
            if config.get(key):
                add(config[key])
    return refs


def load_layout(path: Path = LAYOUT_FILE) -> dict:
    """The layout file as JSON."""
    return json.loads(Path(path).read_text())
