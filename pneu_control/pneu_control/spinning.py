"""The spin loop of every twin node and of the composed graph: an EventsExecutor that
stops when a stop request (or any ``done()``) says so."""
from __future__ import annotations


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
