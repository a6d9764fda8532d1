"""View node: the twin live in Foxglove (``ros2 run pneu_twin view``, ``pneu launch --view``).

Serves a Foxglove WebSocket server (``foxglove-sdk``; subprotocol
``foxglove.sdk.v1``) on ``host:port`` (default ``127.0.0.1:8765``: this machine only
unless told otherwise) and relays the twin's topics to it.  The channels are
:func:`pneu_twin.view.channels.channel_table`: every twin topic with its ``ros2msg``
schema and the CDR bytes as DDS delivered them (raw subscriptions, nothing
re-encoded), plus ``/pneu/view/total`` (JSON: X = x_a + x_b at one plant instant and
the setpoint the splitter applied, :mod:`pneu_twin.view.derived`).  Each message is
logged at its header stamp (plant time; ``/clock`` at its value), so live plots run
on the plant's clock in lock-step and real time alike, and the server's time
(``Time`` capability) follows it.  When plant time goes back (a new run on the
domain) the server starts a new session, so viewers clear their plots.

It never slows the graph.  The streams (states, valves, ``/clock``) are tapped by
best-effort subscriptions with a shallow history (states 8 samples, so that A and B
can be paired by instant; valves and ``/clock`` 1): a reliable writer neither waits
for nor repairs a best-effort reader, and DDS overwrites what the bridge has not
taken.  The taps live on a node of their own that no executor spins; a timer at
``rate_hz`` takes what is waiting and relays the **latest** sample of each stream,
so the view is **decimated** to at most ``rate_hz`` messages per stream (default
100 Hz; the graph runs at 1 kHz) and costs the bridge one take per topic per tick,
whatever the graph's rate.  Setpoints (latched, a few per run) are taken as the
recorder takes them (:data:`pneu_control.contract.SETPOINT_INPUT_QOS`), every one, once.
Towards the viewer the server keeps at most ``backlog`` messages per client and
drops the oldest beyond (foxglove-sdk's ``message_backlog_size``), so a client that
reads slowly, or never, costs memory that is bounded and never blocks a relay.

Setpoints from the view: the server offers ``clientPublish`` (encodings ``json``,
then ``cdr``); a client publication on ``/pneu/setpoint`` is decoded and checked as
every setpoint is (:mod:`pneu_twin.view.client_setpoint`: finite, >= 0, within the
reach of the preset's split), then published latched on ``/pneu/setpoint``, stamped
on this node's clock (the run's sim time with ``use_sim_time``), for the splitter
to apply like any other.  A refused one is logged, sent back to the clients as an
error status, and never published.

Parameters: :data:`PARAMETERS` (``host``, ``port``, ``rate_hz``, ``backlog``, ``preset``:
the parameter set whose split and strokes bound a client setpoint).  On exit it prints
a summary: ticks, messages relayed per topic, derived samples, client setpoints
accepted and refused, the latest plant time seen.
"""
from __future__ import annotations

import queue
import sys

import foxglove
from foxglove.websocket import Capability, ServerListener
from rclpy.node import Node
from rclpy.qos import QoSProfile

from pneu_control.contract import (AXES, CLOCK_TOPIC, SETPOINT_TOPIC, TOPICS_BY_NAME,
                                   TWIN_TOPICS, VIEW_STATE_TAP_QOS, VIEW_STREAM_TAP_QOS,
                                   axis_setpoint_topic, state_topic)
from pneu_control.logic import SetpointSplitter
from pneu_control.node_parameters import declare
from pneu_control.parameters import ParamSpec, Range
from pneu_control.qos import SETPOINT_INPUT_QOS, SETPOINT_QOS, profile
from pneu_control.runtime import StartupError, run_node
from pneu_interfaces.msg import Setpoint
from pneu_twin.raw_taps import take_waiting, tap, taps_node
from pneu_twin.view.channels import TOTAL_TOPIC, channel_table
from pneu_twin.view.client_setpoint import (SUPPORTED_ENCODINGS, ClientChannelInfo,
                                            ClientSetpointError, accept, check_channel)
from pneu_twin.view.derived import TotalTracker, stamp_ns

TAKE_MAX = 64            # samples taken per subscription and tick at most
STATE_AXIS = {state_topic(axis): axis for axis in AXES}
AXIS_SETPOINT = {axis_setpoint_topic(axis): axis for axis in AXES}

PARAMETERS = (
    ParamSpec('host', str, '127.0.0.1', 'interface to serve on (127.0.0.1: this machine only)'),
    ParamSpec('port', int, 8765, 'WebSocket port (0: any free port)', range=Range(0, 65535)),
    ParamSpec('rate_hz', float, 100.0, 'display rate per stream [Hz]',
              range=Range(0.0, 1000.0, low_open=True)),
    ParamSpec('backlog', int, 1024, 'messages the server keeps per client (oldest dropped '
              'beyond)', range=Range(16, 1_000_000)),
    ParamSpec('preset', str, 'paper', 'parameter set whose split and strokes bound a client '
              'setpoint'),
)


class ClientPublications(ServerListener):
    """The server's listener (called on the SDK's threads): client setpoints into a queue.

    Only the queue crosses threads; the node's timer publishes what it finds there.
    The other callbacks keep :class:`foxglove.websocket.ServerListener`'s defaults.
    """

    def __init__(self, splitter: SetpointSplitter) -> None:
        self.splitter = splitter
        self.channels: dict[tuple[int, int], ClientChannelInfo] = {}
        self.results: queue.SimpleQueue = queue.SimpleQueue()   # (value | None, text)

    def on_client_advertise(self, client, channel) -> None:
        info = ClientChannelInfo(channel.topic, channel.encoding, channel.schema_name or '')
        self.channels[(client.id, channel.id)] = info
        try:
            check_channel(info)
        except ClientSetpointError as error:
            self.results.put((None, f'client {client.id} channel {channel.id}: {error}'))

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        self.channels.pop((client.id, client_channel_id), None)

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        info = self.channels.get((client.id, client_channel_id))
        if info is None:
            self.results.put((None, f'client {client.id}: message on channel '
                                    f'{client_channel_id}, which it never advertised'))
            return
        try:
            self.results.put((accept(info, data, self.splitter), ''))
        except ClientSetpointError as error:
            self.results.put((None, f'client {client.id}: refused: {error}'))


class ViewNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs) -> None:
        """:param kwargs: passed to ``rclpy.node.Node``."""
        super().__init__('pneu_view', **kwargs)
        from pneu_twin.model.params import ParameterError, load_params
        values = declare(self, PARAMETERS)
        host, port, backlog = values['host'], values['port'], values['backlog']
        rate_hz = values['rate_hz']
        try:
            self._splitter = load_params(values['preset']).splitter()
        except ParameterError as error:
            raise StartupError(f'preset = {values["preset"]!r}: {error}') from None

        self._fox = foxglove.Context()
        self._channels = {spec.topic: foxglove.Channel(
            spec.topic, message_encoding=spec.message_encoding, context=self._fox,
            schema=foxglove.Schema(name=spec.schema_name, encoding=spec.schema_encoding,
                                   data=spec.schema.encode()))
            for spec in channel_table()}
        self._listener = ClientPublications(self._splitter)
        try:
            self._server = foxglove.start_server(
                name='pneu-twin', host=host, port=port, context=self._fox,
                capabilities=[Capability.ClientPublish, Capability.Time],
                server_listener=self._listener, supported_encodings=list(SUPPORTED_ENCODINGS),
                message_backlog_size=backlog)
        except Exception as error:     # the SDK raises its own error type on a bind failure
            raise StartupError(f'port = {port}: cannot serve on {host}:{port}: {error}') from None

        # The taps: a node no executor spins (the timer takes from it), named apart
        # from the launcher's node-name remap.
        self._taps_node = taps_node(self, 'pneu_view_taps')
        self._taps = [(topic, sub) for topic in (t.name for t in TWIN_TOPICS)
                      for sub in tap(self._taps_node, topic, self._tap_qos(topic))]
        self._tracker = TotalTracker()
        # created at the first client setpoint: until then the view is no publisher of
        # /pneu/setpoint (the recorder counts losses per topic only with one publisher);
        # latched, so the splitter gets the sample once it has discovered the publisher
        self._setpoint_pub = None
        self._seen_setpoints: dict[str, set[bytes]] = {}
        self.relayed = {spec.topic: 0 for spec in channel_table()}
        self.ticks = 0
        self.accepted = 0
        self.refused = 0
        self.latest_plant_ns: int | None = None
        self._timer = self.create_timer(1.0 / rate_hz, self._tick)
        # launchers and tests read the port from this line (port 0 picks a free one)
        print(f'[pneu_view] Foxglove WebSocket server on ws://{host}:{self._server.port} '
              f'(rate {rate_hz:g} Hz per stream, backlog {backlog} messages per client)',
              flush=True)

    @staticmethod
    def _tap_qos(topic: str) -> tuple[QoSProfile, ...]:
        if TOPICS_BY_NAME[topic].latched:
            return SETPOINT_INPUT_QOS
        return (profile(VIEW_STATE_TAP_QOS if topic in STATE_AXIS else VIEW_STREAM_TAP_QOS),)

    def _relay(self, topic: str, data: bytes) -> None:
        t_ns = stamp_ns(data)
        if t_ns == 0:
            t_ns = self.get_clock().now().nanoseconds
        self._channels[topic].log(data, log_time=t_ns)
        self.relayed[topic] += 1

    def _tick(self) -> None:
        self.ticks += 1
        for topic, subscription in self._taps:
            samples = [data for data, _info in take_waiting(subscription, TAKE_MAX)]
            if not samples:
                continue
            if TOPICS_BY_NAME[topic].latched:
                self._relay_setpoints(topic, samples)
                continue
            axis = STATE_AXIS.get(topic)
            if axis is not None:
                restarts = self._tracker.restarts
                for data in samples:
                    self._tracker.add_state(axis, data)
                if self._tracker.restarts != restarts:
                    # plant time went back (a new run): viewers start their plots afresh
                    self._server.clear_session()
            if axis is not None or topic == CLOCK_TOPIC:
                self.latest_plant_ns = stamp_ns(samples[-1])
            self._relay(topic, samples[-1])          # decimated: the latest only
        total = self._tracker.take()
        if total is not None:
            self._channels[TOTAL_TOPIC].log(total.to_json(), log_time=total.stamp_ns)
            self.relayed[TOTAL_TOPIC] += 1
        if self.latest_plant_ns is not None:
            self._server.broadcast_time(self.latest_plant_ns)
        self._publish_client_setpoints()

    def _relay_setpoints(self, topic: str, samples: list[bytes]) -> None:
        seen = self._seen_setpoints.setdefault(topic, set())
        for data in samples:
            if data in seen:          # the same sample through another of the three QoS
                continue
            seen.add(data)
            if len(seen) > 256:
                seen.clear()
                seen.add(data)
            axis = AXIS_SETPOINT.get(topic)
            if axis is not None:
                self._tracker.add_axis_setpoint(axis, data)
            self._relay(topic, data)

    def _publish_client_setpoints(self) -> None:
        while True:
            try:
                value, text = self._listener.results.get_nowait()
            except queue.Empty:
                return
            if value is None:
                self.refused += 1
                self.get_logger().error(f'{text}; nothing published')
                self._server.publish_status(text, foxglove.StatusLevel.Error)
                continue
            msg = Setpoint()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.position = value
            if self._setpoint_pub is None:
                self._setpoint_pub = self.create_publisher(Setpoint, SETPOINT_TOPIC, SETPOINT_QOS)
            self._setpoint_pub.publish(msg)
            self.accepted += 1
            self.get_logger().info(f'client setpoint {value:.6g} m published on {SETPOINT_TOPIC}')

    def summary(self) -> str:
        relayed = ', '.join(f'{topic} {count}' for topic, count in self.relayed.items())
        latest = 'none' if self.latest_plant_ns is None else f'{self.latest_plant_ns * 1e-9:.6f} s'
        return (f'view summary: {self.ticks} ticks, relayed {sum(self.relayed.values())} '
                f'messages ({relayed}), client setpoints accepted {self.accepted} refused '
                f'{self.refused}, latest plant time {latest}, plant time went back '
                f'{self._tracker.restarts} times')

    def destroy_node(self) -> None:
        print(f'[pneu_view] {self.summary()}', file=sys.stderr, flush=True)
        self._server.stop()
        self._taps_node.destroy_node()
        super().destroy_node()


def main(args=None) -> int:
    return run_node('view', ViewNode, args)


if __name__ == '__main__':
    sys.exit(main())
