"""A plain Foxglove WebSocket client for the view's tests and benchmark (no Foxglove code).

It speaks the protocol itself over ``websockets`` (subprotocol ``foxglove.sdk.v1``):
JSON text frames for ``serverInfo``, ``advertise``, ``status``, ``subscribe`` and the
client's own ``advertise``; binary frames for message data (server: opcode 1, u32
subscription id, u64 log time [ns], payload; opcode 2, u64 server time) and for a
client publication (opcode 1, u32 client channel id, payload).  Everything is
little endian.
"""
from __future__ import annotations

import json
import re
import socket
import struct
import time
from collections.abc import Iterable
from dataclasses import dataclass, field

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = 'foxglove.sdk.v1'
SERVER_LINE = re.compile(r'Foxglove WebSocket server on ws://([\d.]+):(\d+)')


@dataclass
class Received:
    """What the client has read so far."""

    server_info: dict | None = None
    channels: dict[str, dict] = field(default_factory=dict)     # topic -> advertised channel
    statuses: list[dict] = field(default_factory=list)
    messages: dict[int, list[tuple[int, bytes]]] = field(default_factory=dict)  # sub id -> (t, data)
    server_time_ns: int | None = None
    frames: int = 0


class FoxgloveClient:
    """One connection to the view's server.

    :param url: e.g. ``ws://127.0.0.1:8765``.
    :param receive_buffer_bytes: SO_RCVBUF of the socket (None: the system's); with
        ``max_queue=1`` and a small buffer a client that stops calling :meth:`read`
        stops reading the socket too: the server sees a client that never reads.
    :param max_queue: frames websockets may buffer before it stops reading the socket.
    """

    def __init__(self, url: str, receive_buffer_bytes: int | None = None,
                 max_queue: int | None = 16, open_timeout_s: float = 30.0) -> None:
        host, port = url.removeprefix('ws://').split(':')
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        if receive_buffer_bytes is not None:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, receive_buffer_bytes)
        sock.settimeout(open_timeout_s)
        sock.connect((host, int(port)))
        sock.settimeout(None)
        self.ws = connect(url, sock=sock, subprotocols=[SUBPROTOCOL], max_size=None,
                          max_queue=max_queue, open_timeout=open_timeout_s,
                          ping_interval=None, legacy=True)
        self.got = Received()
        self._next_sub = 1
        self._next_client_channel = 1
        self.subscriptions: dict[str, int] = {}

    def close(self) -> None:
        self.ws.socket.close()      # no closing handshake: a stuck client may not get one through

    def __enter__(self) -> FoxgloveClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- reading ------------------------------------------------------------------------

    def _handle(self, frame: str | bytes) -> None:
        self.got.frames += 1
        if isinstance(frame, str):
            message = json.loads(frame)
            op = message.get('op')
            if op == 'serverInfo':
                self.got.server_info = message
            elif op == 'advertise':
                for channel in message['channels']:
                    self.got.channels[channel['topic']] = channel
            elif op == 'unadvertise':
                ids = set(message['channelIds'])
                self.got.channels = {t: c for t, c in self.got.channels.items() if c['id'] not in ids}
            elif op == 'status':
                self.got.statuses.append(message)
            return
        if frame[0] == 1:
            sub_id, t_ns = struct.unpack_from('<IQ', frame, 1)
            self.got.messages.setdefault(sub_id, []).append((t_ns, bytes(frame[13:])))
        elif frame[0] == 2:
            (self.got.server_time_ns,) = struct.unpack_from('<Q', frame, 1)

    def read(self, until, timeout_s: float) -> bool:
        """Read frames until ``until(self.got)`` is true (True) or ``timeout_s`` passed or
        the server closed the connection (False)."""
        deadline = time.monotonic() + timeout_s
        while not until(self.got):
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            try:
                self._handle(self.ws.recv(timeout=min(left, 0.5)))
            except TimeoutError:
                continue
            except ConnectionClosed:
                return bool(until(self.got))
        return True

    def wait_channels(self, topics: Iterable[str], timeout_s: float) -> bool:
        wanted = set(topics)
        return self.read(lambda got: wanted <= set(got.channels), timeout_s)

    def received(self, topic: str) -> list[tuple[int, bytes]]:
        """(log time [ns], payload) of every message read on ``topic``'s subscription."""
        return self.got.messages.get(self.subscriptions[topic], [])

    # --- writing ------------------------------------------------------------------------

    def subscribe(self, *topics: str) -> None:
        subs = []
        for topic in topics:
            self.subscriptions[topic] = self._next_sub
            subs.append({'id': self._next_sub, 'channelId': self.got.channels[topic]['id']})
            self._next_sub += 1
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))

    def advertise(self, topic: str, encoding: str, schema_name: str) -> int:
        """Advertise a client channel (``clientPublish``); returns its id."""
        channel_id = self._next_client_channel
        self._next_client_channel += 1
        self.ws.send(json.dumps({'op': 'advertise', 'channels': [
            {'id': channel_id, 'topic': topic, 'encoding': encoding,
             'schemaName': schema_name}]}))
        return channel_id

    def publish(self, channel_id: int, payload: bytes) -> None:
        self.ws.send(struct.pack('<BI', 1, channel_id) + payload)


def server_url(lines: Iterable[str]) -> str | None:
    """The view's URL from its start-up line, or None while it has not printed it."""
    for line in lines:
        match = SERVER_LINE.search(line)
        if match:
            return f'ws://{match.group(1)}:{match.group(2)}'
    return None
