"""Topic names and QoS of the twin's node graph (one place, used by every node and `pneu`).

| topic                                  | reliability | durability      | history        | why |
|----------------------------------------|-------------|-----------------|----------------|-----|
| ``/pneu/setpoint``                     | reliable    | transient_local | keep_last 1    | a setpoint is a state, not an event: a late splitter still gets the current one |
| ``/pneu/a/setpoint``, ``/pneu/b/setpoint`` | reliable | transient_local | keep_last 1    | latched by the splitter, so a (re)started controller gets the current setpoint |
| ``/pneu/a/state``, ``/pneu/b/state``   | reliable    | volatile        | keep_last 10000 | lock-step needs every state delivered |
| ``/pneu/a/valve``, ``/pneu/b/valve``   | reliable    | volatile        | keep_last 10000 | lock-step advances only on an answer; an answer must not be dropped |
| ``/clock``                             | reliable    | volatile        | keep_last 10000 | sim-time followers must see every tick (rosgraph convention is best-effort; reliable lets subscribers of either kind match) |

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
defaults, a bridge) and best-effort clients; a sample several deliver is applied once.  A ``ros2 topic pub`` on a full ROS install
may pass ``--qos-durability transient_local`` so that a splitter started later
still gets the setpoint; a volatile publication reaches a running splitter.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SETPOINT_TOPIC = '/pneu/setpoint'
CLOCK_TOPIC = '/clock'
AXES = ('a', 'b')


def axis_setpoint_topic(axis: str) -> str:
    return f'/pneu/{axis}/setpoint'


def state_topic(axis: str) -> str:
    return f'/pneu/{axis}/state'


def valve_topic(axis: str) -> str:
    return f'/pneu/{axis}/valve'


SETPOINT_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATE_QOS = QoSProfile(depth=10_000, history=HistoryPolicy.KEEP_LAST,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
VALVE_QOS = QoSProfile(depth=10_000, history=HistoryPolicy.KEEP_LAST,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
# The other subscriptions of a setpoint input.  A reliable transient_local reader
# refuses volatile writers, so beside SETPOINT_QOS (latched setpoints, served to a
# late joiner) a setpoint input also subscribes reliable/volatile (ROS's default
# profile: `ros2 topic pub`, bridges; reliable, so a sample sent while the reader is
# still discovering the writer is repaired, not lost) and best-effort/volatile
# (sensor-data clients).  A sample more than one of them delivers is taken once.
SETPOINT_DEFAULT_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                                  reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.VOLATILE)
SETPOINT_ANY_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                              reliability=ReliabilityPolicy.BEST_EFFORT,
                              durability=DurabilityPolicy.VOLATILE)
SETPOINT_INPUT_QOS = (SETPOINT_QOS, SETPOINT_DEFAULT_QOS, SETPOINT_ANY_QOS)
CLOCK_QOS = QoSProfile(depth=10_000, history=HistoryPolicy.KEEP_LAST,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)


def stamp_ns(stamp) -> int:
    """A ``builtin_interfaces/Time`` as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def set_stamp(stamp, t_ns: int) -> None:
    """Write integer nanoseconds into a ``builtin_interfaces/Time``."""
    stamp.sec, stamp.nanosec = divmod(int(t_ns), 1_000_000_000)


def spin(node, until=None) -> None:
    """Spin ``node`` on an EventsExecutor until the context shuts down or ``until`` is done.

    Loops over ``spin_once`` with a timeout instead of calling ``spin()``: in this
    rclpy (7.1.6 wheels) the EventsExecutor's ``spin()`` / untimed
    ``spin_until_future_complete()`` waits inside C++ and never returns to Python until
    the context shuts down, so it neither sees a stop request (the nodes run without
    rclpy's signal handlers, see :mod:`pneu_control.runtime`: the Python-level handler
    runs only between Python bytecodes) nor a future completed by a callback.  A timed
    ``spin_once`` comes back after each callback, or after the timeout when nothing is
    ready, so ``until`` is looked at at least every 0.1 s.
    """
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    try:
        spin_executor(executor, node.context, until)
    finally:
        executor.shutdown()


def spin_executor(executor, context, until=None, timeout_s: float = 0.1) -> None:
    """Run ``executor`` (its nodes) until ``context`` shuts down or ``until`` is done.

    The loop of :func:`spin`, for an executor with several nodes (a composed graph).

    :param timeout_s: longest wait of one ``spin_once`` [s], so the longest delay
        before ``until`` is seen when nothing happens.

    Not ``spin_until_future_complete(future, timeout_sec=...)``, which would save the
    Python round per callback: the EventsExecutor's timed form stays in C++ for as
    long as callbacks keep coming (its timeout counts only while idle), so a lock-step
    graph, never idle, would not see a stop signal until it ended (measured: SIGTERM
    unseen for 60 s).
    """
    while context.ok() and not (until is not None and until.done()):
        try:
            executor.spin_once(timeout_sec=timeout_s)
        except RuntimeError:
            # a Ctrl-C shutdown can land inside the EventsExecutor's wait, which
            # then fails to hand its result back; only then is it not an error
            if context.ok():
                raise
            break
