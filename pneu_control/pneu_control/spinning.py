"""The spin loop of every twin node and of the composed graph: an EventsExecutor that
stops when a stop request (or any ``done()``) says so, looked at every 0.1 s."""
from __future__ import annotations

LOOK_PERIOD_S = 0.1    # how often the stop test is looked at [s, steady clock]


def spin(node, until=None) -> None:
    """Spin ``node`` on an EventsExecutor until the context shuts down or ``until`` is done."""
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    try:
        spin_executor(executor, node, until)
    finally:
        executor.shutdown()


def spin_executor(executor, node, until=None, look_s: float = LOOK_PERIOD_S) -> None:
    """Run ``executor`` (its nodes) until the context shuts down or ``until`` is done.

    :param node: a node of ``executor``: it holds the steady timer that ends each round.
    :param until: anything with ``done()``, looked at once per round.
    :param look_s: the longest round [s]: the delay before ``until`` is seen.

    Each round is one ``spin_until_future_complete`` on a future that a steady timer
    completes ``look_s`` later, so the executor's C++ loop dispatches callback after
    callback without coming back to Python in between (a ``spin_once`` loop paid a
    Python round and the stop test per callback: 20-25 % of a callback's cost,
    benchmarks/bench_graph.py).  Not ``spin()`` nor a future that only the stop
    completes: rclpy 7.1.6's EventsExecutor stays in C++ as long as callbacks keep
    coming (its timeout counts only while idle), and Python's signal handlers run
    only when the main thread runs Python: the timer's callback is that too, so a stop
    signal is seen within ``look_s`` even when the graph is idle.
    """
    from rclpy.clock import Clock, ClockType
    from rclpy.task import Future

    context = node.context
    round_end = [Future()]

    def end_round() -> None:
        if not round_end[0].done():
            round_end[0].set_result(True)

    timer = node.create_timer(look_s, end_round, clock=Clock(clock_type=ClockType.STEADY_TIME))
    try:
        while context.ok() and not (until is not None and until.done()):
            round_end[0] = Future()
            try:
                executor.spin_until_future_complete(round_end[0], timeout_sec=2 * look_s)
            except RuntimeError:
                # a Ctrl-C shutdown can land inside the EventsExecutor's wait, which
                # then fails to hand its result back; only then is it not an error
                if context.ok():
                    raise
                break
    finally:
        if context.ok():
            node.destroy_timer(timer)
