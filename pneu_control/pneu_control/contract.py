"""The twin's contract, in one place: topics, message types, QoS, frame ids, defaults.

Plain Python, no ROS: the nodes, the launcher and the recorder read it, and so do the
ROS-free bag reader and analysis (a machine with only PyPI).  ``pneu_control.qos``
turns the QoS specs below into rclpy profiles; nothing else spells a topic name, a
message type or a QoS setting.

| topic                                  | reliability | durability      | history        | why |
|----------------------------------------|-------------|-----------------|----------------|-----|
| ``/pneu/setpoint``                     | reliable    | transient_local | keep_last 1    | a setpoint is a state, not an event: a late splitter still gets the current one |
| ``/pneu/a/setpoint``, ``/pneu/b/setpoint`` | reliable | transient_local | keep_last 1    | latched by the splitter, so a (re)started controller gets the current setpoint |
| ``/pneu/a/state``, ``/pneu/b/state``   | reliable    | volatile        | keep_last 10000 | lock-step needs every state delivered |
| ``/pneu/a/valve``, ``/pneu/b/valve``   | reliable    | volatile        | keep_last 10000 | lock-step advances only on an answer; an answer must not be dropped |
| ``/clock``                             | reliable    | volatile        | keep_last 10000 | lock-step only, every :data:`CLOCK_PERIOD_S` of sim time (10 ms); rosgraph convention is best-effort, reliable lets subscribers of either kind match |
| ``/pneu/plant/run_end``                | reliable    | transient_local | keep_last 1    | the plant's end-of-run record, once: a recorder still running when the plant ends gets it even if it matched late |

Why 10000 and not 10: the handshake partners (plant, controllers) never have more
than one sample in flight, so for them depth 1 would do; the depth is for the
readers outside the handshake (the recorder, a test, a plot).  A reliable
keep-last writer drops its oldest sample once its history is full, acknowledged
or not, so a recorder starved of CPU for more than depth periods loses samples
(with depth 10 and 100 a recorder at start-up on a loaded machine lost 50-90
samples per topic; with 1000, nine L9 trials two at a time beside other work lost up
to a third of a 5 s run).  10000 samples = 10 s of backlog at 1 kHz, under a MB per
topic, allocated only as the backlog grows.  The lock-step plant does not wait for
readers outside the handshake: waiting for acknowledgements costs a heartbeat
period (seconds) per wait in Fast DDS.

A best-effort subscriber matches a reliable publisher (a live plot may use it); a
reliable subscriber does not match a best-effort publisher, and a transient_local
subscriber does not match a volatile publisher.  So the splitter takes
``/pneu/setpoint`` (and the recorder every setpoint topic) through the three
subscriptions of :data:`SETPOINT_INPUT_QOS`: latched setpoints (also for a
splitter started later), ROS's default profile (``ros2 topic pub`` with its
defaults, a bridge) and best-effort clients; a sample several deliver is applied once.
A ``ros2 topic pub`` on a full ROS install may pass ``--qos-durability transient_local``
so that a splitter started later still gets the setpoint; a volatile publication
reaches a running splitter.

Frame ids: ``header.frame_id`` of every state carries the plant's run id
(:data:`RUN_ID_FIELD`); a controller echoes it in its commands and the splitter in
its axis setpoints, so a node can tell a rival graph's samples from its own.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

# --- message types (``pkg/msg/Type``) --------------------------------------------------
SETPOINT_TYPE = 'pneu_interfaces/msg/Setpoint'
CYLINDER_STATE_TYPE = 'pneu_interfaces/msg/CylinderState'
VALVE_COMMAND_TYPE = 'pneu_interfaces/msg/ValveCommand'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'
RUN_END_TYPE = 'pneu_interfaces/msg/RunEnd'

# --- topic names -----------------------------------------------------------------------
AXES: tuple[str, ...] = ('a', 'b')
SETPOINT_TOPIC = '/pneu/setpoint'
CLOCK_TOPIC = '/clock'
_NAMESPACE = '/pneu'
# The plant's end-of-run record: what it published (states per axis, the last one's
# stamp) and how the run ended, so a recording's missing tail can be told.
RUN_END_TOPIC = f'{_NAMESPACE}/plant/run_end'


def _check_axis(axis: str) -> str:
    if axis not in AXES:
        raise ValueError(f'axis = {axis!r} is not one of {AXES}')
    return axis


def axis_setpoint_topic(axis: str) -> str:
    """The splitter's setpoint of one cylinder, e.g. ``/pneu/a/setpoint``."""
    return f'{_NAMESPACE}/{_check_axis(axis)}/setpoint'


def state_topic(axis: str) -> str:
    """The plant's state of one cylinder (position transducer, pressures)."""
    return f'{_NAMESPACE}/{_check_axis(axis)}/state'


def valve_topic(axis: str) -> str:
    """One controller's valve command."""
    return f'{_NAMESPACE}/{_check_axis(axis)}/valve'


# The live view's derived sample (X = x_a + x_b, the applied setpoint): a Foxglove
# channel of the view's server (JSON), never a DDS topic.
VIEW_TOTAL_TOPIC = f'{_NAMESPACE}/view/total'

SETPOINT_A_TOPIC, SETPOINT_B_TOPIC = (axis_setpoint_topic(axis) for axis in AXES)
STATE_A_TOPIC, STATE_B_TOPIC = (state_topic(axis) for axis in AXES)
VALVE_A_TOPIC, VALVE_B_TOPIC = (valve_topic(axis) for axis in AXES)


# --- QoS, as plain data ------------------------------------------------------------------
@dataclass(frozen=True)
class QosSpec:
    """A QoS profile without rclpy (``pneu_control.qos.profile`` makes the rclpy one).

    :param depth: keep-last history depth [samples].
    :param reliability: ``reliable`` or ``best_effort``.
    :param durability: ``transient_local`` (latched) or ``volatile``.
    """

    depth: int
    reliability: Literal['reliable', 'best_effort'] = 'reliable'
    durability: Literal['transient_local', 'volatile'] = 'volatile'

    @property
    def latched(self) -> bool:
        return self.durability == 'transient_local'


STREAM_DEPTH = 10_000     # see the module docstring: backlog for readers outside the handshake
SETPOINT_QOS = QosSpec(depth=1, durability='transient_local')
STATE_QOS = QosSpec(depth=STREAM_DEPTH)
VALVE_QOS = QosSpec(depth=STREAM_DEPTH)
CLOCK_QOS = QosSpec(depth=STREAM_DEPTH)
RUN_END_QOS = QosSpec(depth=1, durability='transient_local')
# The other subscriptions of a setpoint input.  A reliable transient_local reader
# refuses volatile writers, so beside SETPOINT_QOS (latched setpoints, served to a
# late joiner) a setpoint input also subscribes reliable/volatile (ROS's default
# profile: `ros2 topic pub`, bridges; reliable, so a sample sent while the reader is
# still discovering the writer is repaired, not lost) and best-effort/volatile
# (sensor-data clients).  A sample more than one of them delivers is taken once.
SETPOINT_DEFAULT_QOS = QosSpec(depth=10)
SETPOINT_ANY_QOS = QosSpec(depth=10, reliability='best_effort')
SETPOINT_INPUT_QOS: tuple[QosSpec, ...] = (SETPOINT_QOS, SETPOINT_DEFAULT_QOS, SETPOINT_ANY_QOS)
# The live view's taps on the streams: best effort, which no reliable writer waits for
# or repairs, with a shallow history: the states 8 samples (A and B are at most a
# period apart, so they can be paired by instant), the valves and /clock the latest.
VIEW_STATE_TAP_QOS = QosSpec(depth=8, reliability='best_effort')
VIEW_STREAM_TAP_QOS = QosSpec(depth=1, reliability='best_effort')


# --- the topic table ---------------------------------------------------------------------
@dataclass(frozen=True)
class TwinTopic:
    """One topic of the twin.

    :param name: fully qualified topic name, e.g. ``/pneu/a/state``.
    :param msgtype: ROS type as ``pkg/msg/Type``.
    :param qos: the publisher's QoS.
    """

    name: str
    msgtype: str
    qos: QosSpec

    @property
    def latched(self) -> bool:
        """The publisher keeps its last message for late subscribers (the setpoints)."""
        return self.qos.latched


TWIN_TOPICS: tuple[TwinTopic, ...] = (
    TwinTopic(SETPOINT_TOPIC, SETPOINT_TYPE, SETPOINT_QOS),
    *(TwinTopic(axis_setpoint_topic(axis), SETPOINT_TYPE, SETPOINT_QOS) for axis in AXES),
    *(TwinTopic(state_topic(axis), CYLINDER_STATE_TYPE, STATE_QOS) for axis in AXES),
    *(TwinTopic(valve_topic(axis), VALVE_COMMAND_TYPE, VALVE_QOS) for axis in AXES),
    TwinTopic(CLOCK_TOPIC, CLOCK_TYPE, CLOCK_QOS),
    TwinTopic(RUN_END_TOPIC, RUN_END_TYPE, RUN_END_QOS),
)
TOPICS_BY_NAME: dict[str, TwinTopic] = {topic.name: topic for topic in TWIN_TOPICS}

# --- frame ids ---------------------------------------------------------------------------
RUN_ID_FIELD = 'header.frame_id'   # carries the plant's run id (see the module docstring)

# --- the twin's defaults (the paper's manipulator) ----------------------------------------
SPLIT_RATIO_A = 0.9        # share of a move given to cylinder A (coarse); B gets the rest
STROKE_A_M = 0.3           # stroke of cylinder A [m]
STROKE_B_M = 0.2           # stroke of cylinder B [m]
CONTROL_PERIOD_S = 1e-3    # plant publication / controller period [s]
# A lock-step plant publishes /clock at t = 0, then every CLOCK_PERIOD_S of sim time
# (and at a run's last state) [s]: the states carry their own stamps, which is all the
# controllers use; /clock only moves sim-time followers' clocks (the recorder's
# log_time, a view, ros2 tools), which ROS lets tick slower than the data.  Every step
# cost the plant a third publication per step for no reader of the handshake.
CLOCK_PERIOD_S = 0.01
# Real time: a valve command older than this is stale and its valve is centred [s].  From
# measured gaps between two commands of healthy controllers (benchmarks/bench_graph.py
# part 4, 10 s real-time runs on the 2 shared cores, other work beside, load average
# 4-17): up to 126-285 ms as the machine was, 327-348 ms with two busy CPU loops beside
# (a descheduled controller); 0.1 s tripped in both.  1 s is about 3x the worst gap, and
# tripped in none of those runs.  It bounds how long a dead controller's last command
# holds; it cannot bound the travel (the preset moves at up to 1.3 m/s: a full stroke
# takes about 0.3 s).
COMMAND_TIMEOUT_S = 1.0
GAIN_V_PER_M = 10.0        # P gain of both controllers [V/m]
