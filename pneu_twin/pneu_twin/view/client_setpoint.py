"""A setpoint published by a Foxglove client (the Publish panel), decoded and validated, ROS-free.

The server advertises the ``clientPublish`` capability with the encodings of
:data:`SUPPORTED_ENCODINGS`: ``json`` first (what Foxglove's Publish panel sends when
the server lists it: the panel's JSON text, ``{"position": 0.05}``) and ``cdr`` (a
serialized ``pneu_interfaces/msg/Setpoint``, as a ROS-aware client sends).  Only
``/pneu/setpoint`` is accepted.  The value is checked exactly as ``pneu setpoint`` and
the splitter check it (:meth:`pneu_control.logic.SetpointSplitter.check`: finite,
>= 0, within the reach of the split); a refused one is never published.  The
client's header, if any, is ignored: the bridge stamps the setpoint on its own clock
(the run's sim time in lock-step), as every setpoint of the run is stamped.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass

from pneu_control.contract import SETPOINT_TOPIC, SETPOINT_TYPE
from pneu_control.logic import SetpointSplitter
from pneu_twin.bag.cdr import SETPOINT, CdrError, decode_message

SUPPORTED_ENCODINGS = ('json', 'cdr')
# what a client may name the schema of a setpoint channel ('' = not named: JSON)
SETPOINT_SCHEMA_NAMES = ('', SETPOINT_TYPE, SETPOINT_TYPE.replace('/msg/', '/'))


class ClientSetpointError(ValueError):
    """A client publication that is not a valid setpoint; the message is one line
    naming the field and what is allowed."""


@dataclass(frozen=True)
class ClientChannelInfo:
    """What a client advertised for a channel it publishes on.

    :param topic: the topic it publishes to.
    :param encoding: its message encoding.
    :param schema_name: the schema (message type) it names, '' when none.
    """

    topic: str
    encoding: str
    schema_name: str = ''


def check_channel(channel: ClientChannelInfo) -> None:
    """Refuse a client channel the bridge will not take setpoints from.

    :raises ClientSetpointError: naming the field and the allowed values.
    """
    if channel.topic != SETPOINT_TOPIC:
        raise ClientSetpointError(f'topic = {channel.topic!r}: the view takes client '
                                  f'publications on {SETPOINT_TOPIC} only')
    if channel.encoding not in SUPPORTED_ENCODINGS:
        raise ClientSetpointError(f'encoding = {channel.encoding!r} must be one of '
                                  f'{", ".join(SUPPORTED_ENCODINGS)}')
    if channel.schema_name not in SETPOINT_SCHEMA_NAMES:
        raise ClientSetpointError(f'schemaName = {channel.schema_name!r} must be '
                                  f'{SETPOINT_TYPE}')


def decode_position(channel: ClientChannelInfo, data: bytes) -> float:
    """The ``position`` [m] of one client message, not yet range-checked.

    :raises ClientSetpointError: when the message has no numeric ``position``.
    """
    check_channel(channel)
    if channel.encoding == 'cdr':
        try:
            return float(decode_message(SETPOINT, data)['position'])
        except CdrError as error:
            raise ClientSetpointError(f'a cdr message on {SETPOINT_TOPIC} is not a '
                                      f'{SETPOINT_TYPE}: {error}') from None
    try:
        message = json.loads(bytes(data).decode('utf-8'))   # NaN and Infinity parse: refused below
    except (UnicodeDecodeError, ValueError) as error:
        raise ClientSetpointError(f'a json message on {SETPOINT_TOPIC} is not JSON: {error}') from None
    value = message.get('position') if isinstance(message, dict) else None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ClientSetpointError(f'position = {value!r} must be a number of metres '
                                  '(message {"position": 0.05})')
    return float(value)


def accept(channel: ClientChannelInfo, data: bytes, splitter: SetpointSplitter) -> float:
    """The setpoint [m] of one client message, checked as every setpoint is.

    :param splitter: the split and strokes of the running preset (they set the reach).
    :raises ClientSetpointError: naming the field and the allowed range.
    """
    position = decode_position(channel, data)
    try:
        splitter.check(position)
    except ValueError as error:
        raise ClientSetpointError(f'{error} m') from None
    assert math.isfinite(position)
    return position
