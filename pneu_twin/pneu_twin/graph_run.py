"""Run the twin's graph to its end: the orchestration ``pneu launch`` and ``pneu doe`` share.

Given the nodes (:mod:`pneu_twin.graph_wiring`), a scenario's setpoint and where to
run them, :func:`run_graph` starts them, publishes the setpoint (latched), waits until
the plant ends, a node dies, another twin is found on the domain or a stop signal
comes, then stops the graph in :func:`~pneu_twin.graph_wiring.stop_order` and says
what happened in ``[launch] ...`` lines.  Exit status: 0 when the run ended as
asked, 1 when a node died (or failed to start) or another twin shares the ROS domain,
130 after Ctrl-C or SIGTERM, 129 after SIGHUP.

Two ways to run the same nodes: one process each under the supervisor
(:class:`pneu_twin.launcher.Launcher`), or composed in this process
(:func:`pneu_twin.composed.run_composed`).  A study that runs graphs in parallel,
each in its own ROS domain, runs each as :func:`main` of a :func:`host_process`
description in a process of its own, whose environment names the domain: ``python -m
pneu_twin.graph_run GRAPH_JSON`` under the supervisor, or a child forked by a warm
:mod:`pneu_twin.graph_worker` (``pneu doe``'s default: no start-up per trial).
"""
from __future__ import annotations

import json
import os
import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

from pneu_twin.graph_wiring import NodeSpec, stop_order
from pneu_twin.launcher import ModuleProcess

# A lock-step setpoint applies from state 0; it is stamped 1 ns, the first instant on
# the run's clock, because a zero stamp means "unstamped" in ROS (see bag.reader).
FIRST_INSTANT_NS = 1
EXIT_SIGNALS = {signal.SIGTERM: 130, signal.SIGHUP: 129}


class Stop(KeyboardInterrupt):
    """A stop signal (SIGTERM, SIGHUP) handled like Ctrl-C; carries the exit status."""

    def __init__(self, status: int) -> None:
        super().__init__()
        self.status = status


def _raise_stop(signum: int, _frame: object) -> None:
    raise Stop(EXIT_SIGNALS[signal.Signals(signum)])


def say(text: str) -> None:
    print(text, flush=True)


def conflict_line(domain_id: int, who: Sequence[str]) -> str:
    """The one line of a run void because another twin shares the domain.

    :param who: names of the nodes that found the rival.
    """
    return (f'[launch] error: another twin graph shares ROS_DOMAIN_ID {domain_id} '
            f'(seen by {", ".join(who)}); its data and ours are mixed, this run is void: '
            'stop the other one or set a free ROS_DOMAIN_ID')


def run_graph(specs: Sequence[NodeSpec], *, domain_id: int, setpoint_m: float | None = None,
              setpoint_stamp_ns: int | None = None, composed: bool = False,
              executor: str | None = None, gate: Any = None,
              on_stepped: Callable[[], None] | None = None) -> int:
    """Run ``specs`` until the plant ends (or a stop), stop them in order; the exit status.

    :param domain_id: the ROS_DOMAIN_ID the graph runs on (this process's), for messages.
    :param setpoint_m: total setpoint [m] published latched from the start, or None.
    :param setpoint_stamp_ns: its header stamp [ns] (lock-step: :data:`FIRST_INSTANT_NS`);
        None: the wall clock now.
    :param composed: every node in this process, one executor (else a process each).
    :param executor: a composed graph's executor (``'events'``, ``'single'``; None: default).
    :param gate: composed only: anything with ``done()``; the plant steps only once it
        is done (:func:`pneu_twin.composed.run_composed`); None: at once.
    :param on_stepped: composed only: called once the plant's stepping has ended.
    :raises ValueError: ``gate`` or ``on_stepped`` for a graph of processes.
    """
    if composed:
        return _run_composed(specs, domain_id, setpoint_m, setpoint_stamp_ns, executor,
                             gate, on_stepped)
    if gate is not None or on_stepped is not None:
        raise ValueError('gate and on_stepped are for a composed graph')
    return _run_processes(specs, domain_id, setpoint_m, setpoint_stamp_ns)


def _run_processes(specs: Sequence[NodeSpec], domain_id: int, setpoint_m: float | None,
                   setpoint_stamp_ns: int | None) -> int:
    from pneu_control.graph_guard import CONFLICT_EXIT
    from pneu_control.runtime import STOP_HUNG_EXIT
    from pneu_twin.launcher import Launcher
    from pneu_twin.setpoint_client import LatchedSetpoint

    def conflict() -> str | None:
        who = [n.name for n in launcher.nodes.values() if n.returncode == CONFLICT_EXIT]
        return conflict_line(domain_id, who) if who else None

    launcher = Launcher(out=sys.stdout)
    setpoint = None
    previous = {s: signal.signal(s, _raise_stop) for s in EXIT_SIGNALS}
    status = 0
    try:
        launcher.start(specs)
        if setpoint_m is not None:
            setpoint = LatchedSetpoint(setpoint_m, node_name='pneu_launch_setpoint',
                                       stamp_ns=setpoint_stamp_ns)
            say(f'[launch] setpoint {setpoint_m:g} m published (latched)')
        outcome = launcher.wait(until='plant')
        found = conflict()
        if found:
            say(found)
            status = 1
        elif outcome == 'died':
            for node in launcher.died():
                say(f'[launch] {node.name} died (exit status {node.returncode})')
            status = 1
        elif launcher['plant'].returncode not in (0, STOP_HUNG_EXIT):
            say(f"[launch] plant exited with status {launcher['plant'].returncode}")
            status = 1
        else:
            say('[launch] scenario done; stopping the other nodes')
    except KeyboardInterrupt as stop:
        say('[launch] interrupted; stopping the nodes')
        status = stop.status if isinstance(stop, Stop) else 130
    finally:
        # a second signal during the orderly stop must not cut it short
        for signum in EXIT_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)
        codes = launcher.stop(order=stop_order([spec.name for spec in specs]))
        if setpoint is not None:
            setpoint.close()
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    if status == 0:
        found = conflict()   # found while stopping
        if found:
            say(found)
            return 1
    for name, rc in codes.items():
        if rc == STOP_HUNG_EXIT:
            # its work was done when it was asked to stop; only its ROS clean-up hung
            say(f'[launch] warning: {name} hung in its ROS clean-up after the stop and ended '
                'without it (its stacks are in the log above)')
    bad = {name: rc for name, rc in codes.items()
           if rc not in (0, None, STOP_HUNG_EXIT) and status < 128}
    if bad and status == 0:
        say(f'[launch] nodes exited with errors: {bad}')
        status = 1
    return status


def _run_composed(specs: Sequence[NodeSpec], domain_id: int, setpoint_m: float | None,
                  setpoint_stamp_ns: int | None, executor: str | None, gate: Any,
                  on_stepped: Callable[[], None] | None) -> int:
    """The same nodes in this process (:mod:`pneu_twin.composed`); the same lines and
    exit statuses as the processes."""
    from pneu_twin.composed import run_composed
    from pneu_twin.composed_spin import DEFAULT_EXECUTOR

    # node logs on stdout, like the launcher's merged child output (read at rclpy.init)
    os.environ.setdefault('RCUTILS_LOGGING_USE_STDOUT', '1')
    os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    started = (lambda: say(f'[launch] setpoint {setpoint_m:g} m published (latched)')) \
        if setpoint_m is not None else None
    outcome = run_composed(specs, setpoint_m=setpoint_m, setpoint_stamp_ns=setpoint_stamp_ns,
                           executor=executor or DEFAULT_EXECUTOR, on_started=started,
                           gate=gate, on_stepped=on_stepped)
    for line in outcome.errors:
        say(f'[launch] {line}')
    if outcome.ended == 'conflict':
        say(conflict_line(domain_id, outcome.conflicts))
        return 1
    if outcome.ended == 'stopped':
        say(stop_line(outcome.signum, outcome.stop_at_ns, outcome.stepped_ns))
        return 129 if outcome.signum == signal.SIGHUP else 130
    if outcome.ended == 'done':
        say('[launch] scenario done; stopping the other nodes')
        return 0
    return 1


def stop_line(signum: int | None, stop_at_ns: int | None, stepped_ns: int | None) -> str:
    """The line of a composed graph stopped by a signal, with the signal's wall time
    and how long after it the plant's stepping ended (the stop's own delay)."""
    if signum is None or stop_at_ns is None or stepped_ns is None:
        return '[launch] interrupted; stopping the nodes'
    return (f'[launch] interrupted; stopping the nodes ({signal.Signals(signum).name} at '
            f'{stop_at_ns / 1e9:.6f} s wall clock; stepping ended '
            f'{(stepped_ns - stop_at_ns) / 1e9:.3f} s later)')


HOST_NAME = 'graph'


def host_process(specs: Sequence[NodeSpec], *, setpoint_m: float | None = None,
                 setpoint_stamp_ns: int | None = None, composed: bool = False) -> ModuleProcess:
    """The whole graph as one supervised process (:func:`main`), named :data:`HOST_NAME`:
    for a caller that runs graphs in ROS domains other than its own."""
    graph = {'specs': [spec.to_dict() for spec in specs], 'setpoint_m': setpoint_m,
             'setpoint_stamp_ns': setpoint_stamp_ns, 'composed': composed}
    return ModuleProcess(HOST_NAME, 'pneu_twin.graph_run', (json.dumps(graph),))


def main(argv: Sequence[str] | None = None, *, gate: Any = None,
         on_stepped: Callable[[], None] | None = None) -> int:
    """``python -m pneu_twin.graph_run GRAPH_JSON``: :func:`run_graph` of a
    :func:`host_process` description, on this process's ROS_DOMAIN_ID (``gate`` and
    ``on_stepped``: a graph worker's child, see :func:`run_graph`)."""
    (text,) = sys.argv[1:] if argv is None else argv
    graph = json.loads(text)
    domain_id = int(os.environ.get('ROS_DOMAIN_ID', '0') or 0)
    say(f'[launch] ROS_DOMAIN_ID {domain_id}')   # the log says where the graph ran
    return run_graph([NodeSpec.from_dict(spec) for spec in graph['specs']],
                     domain_id=domain_id,
                     setpoint_m=graph['setpoint_m'],
                     setpoint_stamp_ns=graph['setpoint_stamp_ns'], composed=graph['composed'],
                     gate=gate, on_stepped=on_stepped)


if __name__ == '__main__':
    sys.exit(main())
