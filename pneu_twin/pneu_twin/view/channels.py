"""The live view's channel table: what the Foxglove server advertises, ROS-free.

Every twin topic (:data:`pneu_control.contract.TWIN_TOPICS`) becomes one channel with the
topic's name, its ROS 2 message definition as a ``ros2msg`` schema (the text the
recorder writes into bags, dependencies included, so Foxglove decodes live data and
bags alike) and ``cdr`` message encoding: the bridge relays the bytes DDS delivered,
never re-encoded.  One more channel, :data:`TOTAL_TOPIC`, carries the derived sample
(:mod:`.derived`) as JSON with a JSON schema.
"""
from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from pneu_control.contract import TWIN_TOPICS
from pneu_control.contract import VIEW_TOTAL_TOPIC as TOTAL_TOPIC
from pneu_twin.bag.schemas import ros2msg_schema

TOTAL_SCHEMA_NAME = 'pneu_twin.view.Total'

# The derived sample's fields, as the JSON schema states them (SI units in the names).
TOTAL_JSON_SCHEMA: dict = {
    'title': TOTAL_SCHEMA_NAME,
    'description': 'Total position X = x_a + x_b of the manipulator at one plant instant, '
                   'with the total setpoint the splitter applied (live view only).',
    'type': 'object',
    'properties': {
        'timestamp': {'type': 'object', 'description': 'plant time of both states',
                      'properties': {'sec': {'type': 'integer'},
                                     'nsec': {'type': 'integer'}}},
        'x_m': {'type': 'number', 'description': 'X = x_a + x_b [m]'},
        'x_a_m': {'type': 'number', 'description': 'position of cylinder A [m]'},
        'x_b_m': {'type': 'number', 'description': 'position of cylinder B [m]'},
        'setpoint_m': {'type': ['number', 'null'],
                       'description': 'total setpoint applied by the splitter '
                                      '(x_a setpoint + x_b setpoint) [m]; null before one'},
        'error_m': {'type': ['number', 'null'],
                    'description': 'setpoint_m - x_m [m]; null before a setpoint'},
    },
    'required': ['timestamp', 'x_m', 'x_a_m', 'x_b_m', 'setpoint_m', 'error_m'],
}


@dataclass(frozen=True)
class ViewChannel:
    """One channel the server advertises.

    :param topic: channel topic (the ROS topic for relayed ones).
    :param schema_name: e.g. ``pneu_interfaces/msg/CylinderState``.
    :param schema_encoding: ``ros2msg`` or ``jsonschema``.
    :param schema: the schema text (UTF-8 when sent).
    :param message_encoding: ``cdr`` (relayed bytes) or ``json`` (derived).
    :param relayed: a twin topic relayed as received (False: built by the bridge).
    """

    topic: str
    schema_name: str
    schema_encoding: str
    schema: str
    message_encoding: str
    relayed: bool


def channel_table(prefixes: Sequence[Path] | None = None) -> tuple[ViewChannel, ...]:
    """Every twin topic as a ``ros2msg``/``cdr`` channel, then the derived channel.

    :param prefixes: ament prefixes holding the ``.msg`` files (default:
        ``AMENT_PREFIX_PATH``, as the recorder).
    :raises pneu_twin.bag.schemas.SchemaError: when a message definition is missing.
    """
    relayed = tuple(ViewChannel(t.name, t.msgtype, 'ros2msg', ros2msg_schema(t.msgtype, prefixes),
                                'cdr', True) for t in TWIN_TOPICS)
    total = ViewChannel(TOTAL_TOPIC, TOTAL_SCHEMA_NAME, 'jsonschema',
                        json.dumps(TOTAL_JSON_SCHEMA), 'json', False)
    return relayed + (total,)
