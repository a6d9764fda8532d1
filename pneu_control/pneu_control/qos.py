"""rclpy QoS profiles of the twin's topics, made from the contract's plain specs.

Topic names, types and the QoS table with its reasons are in
:mod:`pneu_control.contract`.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from . import contract
from .contract import AXES, CLOCK_TOPIC, SETPOINT_TOPIC  # noqa: F401  (users' names, for now)
from .contract import axis_setpoint_topic, state_topic, valve_topic  # noqa: F401

_RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
                'best_effort': ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {'transient_local': DurabilityPolicy.TRANSIENT_LOCAL,
               'volatile': DurabilityPolicy.VOLATILE}


def profile(spec: contract.QosSpec) -> QoSProfile:
    """The rclpy profile of a contract QoS spec (keep-last history)."""
    return QoSProfile(depth=spec.depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=_RELIABILITY[spec.reliability],
                      durability=_DURABILITY[spec.durability])


SETPOINT_QOS = profile(contract.SETPOINT_QOS)
STATE_QOS = profile(contract.STATE_QOS)
VALVE_QOS = profile(contract.VALVE_QOS)
CLOCK_QOS = profile(contract.CLOCK_QOS)
SETPOINT_DEFAULT_QOS = profile(contract.SETPOINT_DEFAULT_QOS)
SETPOINT_ANY_QOS = profile(contract.SETPOINT_ANY_QOS)
SETPOINT_INPUT_QOS = tuple(profile(spec) for spec in contract.SETPOINT_INPUT_QOS)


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
