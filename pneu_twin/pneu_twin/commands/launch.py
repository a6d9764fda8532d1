"""Start the twin's node graph (plant, two controllers, splitter; recorder on request).

Each node runs in its own process and its log lines are shown prefixed with the
node's name.  Ctrl-C, SIGTERM and SIGHUP stop all of them (SIGINT, then
SIGTERM/SIGKILL after a grace period); if the launcher is killed outright the nodes
end by themselves (pneu_twin.lifeline).  With --duration the plant stops after that
much plant time and the launcher then stops the rest.  Exit status: 0 when the run
ended as asked, 1 when a node died (or failed to start) or another twin shares the
ROS domain, 130 after Ctrl-C or SIGTERM, 129 after SIGHUP.

One twin per ROS domain: a scenario run (--sim-time with --setpoint and --duration)
claims a free ROS_DOMAIN_ID of its own unless ROS_DOMAIN_ID is set, as `pneu demo`
does.  Otherwise the launcher first looks for twin nodes already on the domain and
refuses to start beside them; while running, every node watches for a second twin
(pneu_control.graph_guard) and the launcher reports a conflict in one line.

--sim-time runs lock-step: the plant owns /clock and advances only when both
controllers answered; with --setpoint the controllers wait for it, so the step
starts at t = 0 exactly as in the offline simulation.  Without --sim-time the plant
runs in real time at its period.

--view [PORT] adds the live view (pneu_twin.view_node): a Foxglove WebSocket server
on 127.0.0.1:PORT (default 8765; --view-host to serve elsewhere) relaying the twin's
topics, decimated for display, with setpoints from Foxglove's Publish panel.
"""
from __future__ import annotations

import argparse
import math
import signal
import sys
from dataclasses import dataclass

from pneu_twin.commands.usage import UsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--sim-time', action='store_true',
                        help='lock-step sim time (the plant owns /clock); default: real time')
    parser.add_argument('--params', default='paper', metavar='FILE',
                        help="plant parameters: a preset name or YAML file (default 'paper'); "
                             'the controllers and the splitter take their gain, split and '
                             'strokes from it')
    parser.add_argument('--setpoint', type=float, metavar='M',
                        help='total setpoint [m] published (latched) before step 0')
    parser.add_argument('--duration', type=float, metavar='S',
                        help='stop after S seconds of plant time (default: until Ctrl-C)')
    parser.add_argument('--record', metavar='BAG',
                        help='also run the recorder node, writing this MCAP file')
    parser.add_argument('--period', type=float, default=1e-3, metavar='S',
                        help='control period [s] (default 0.001)')
    parser.add_argument('--view', type=int, nargs='?', const=VIEW_PORT, metavar='PORT',
                        help='also run the live view: a Foxglove WebSocket server on PORT '
                             f'(default {VIEW_PORT}; open ws://localhost:PORT in Foxglove)')
    parser.add_argument('--view-host', default='127.0.0.1', metavar='HOST',
                        help='interface the view serves on (default 127.0.0.1: this machine '
                             'only; 0.0.0.0 for every interface)')
    parser.add_argument('--composed', action='store_true',
                        help='run every node in this one process with one executor (as ROS 2 '
                             'composition does); default: one process per node')
    # which executor spins a composed graph (for the benchmark's comparison)
    parser.add_argument('--executor', default=None, help=argparse.SUPPRESS)


VIEW_PORT = 8765


def view_spec(args: argparse.Namespace) -> NodeSpec:
    """The view node of ``--view`` (the port checked free first, so a taken one costs no run)."""
    import socket

    from pneu_twin.launcher import NodeSpec
    if not 0 <= args.view <= 65535:
        raise UsageError(f'--view {args.view} is outside the allowed range [0, 65535]')
    try:
        with socket.create_server((args.view_host, args.view)):
            pass
    except OSError as error:
        raise UsageError(f'--view {args.view}: cannot serve on {args.view_host}:{args.view} '
                         f'({error.strerror or error})') from None
    return NodeSpec('view', 'pneu_twin.view_node',
                    {'host': args.view_host, 'port': args.view, 'preset': args.params,
                     'use_sim_time': bool(args.sim_time)})


EXIT_SIGNALS = {signal.SIGTERM: 130, signal.SIGHUP: 129}


class Stop(KeyboardInterrupt):
    """A stop signal (SIGTERM, SIGHUP) handled like Ctrl-C; carries the exit status."""

    def __init__(self, status: int) -> None:
        super().__init__()
        self.status = status


def _raise_stop(signum, _frame) -> None:
    raise Stop(EXIT_SIGNALS[signal.Signals(signum)])


@dataclass
class DomainChoice:
    """The ROS_DOMAIN_ID of a run.

    :param lease: the claim held for the run, or None when the user chose the id.
    :param added_env: variables this run put into ``os.environ`` (taken out again).
    """

    domain_id: int
    lease: object | None = None
    added_env: tuple[str, ...] = ()
    claimed_by_parent: bool = False

    @property
    def claimed(self) -> bool:
        """Claimed for this run (here or by the process that started it): no probe needed."""
        return self.lease is not None or self.claimed_by_parent

    def release(self) -> None:
        import os
        for key in self.added_env:
            os.environ.pop(key, None)
        if self.lease is not None:
            self.lease.release()


def claim_domain_if_unset(scenario: bool) -> DomainChoice:
    """The ROS_DOMAIN_ID this run uses; a scenario claims a free one unless the user set one."""
    import os
    if scenario and 'ROS_DOMAIN_ID' not in os.environ:
        from pneu_twin.domain import claim_domain
        lease = claim_domain()
        added = {k: v for k, v in lease.env().items() if k not in os.environ}
        os.environ.update(added)
        return DomainChoice(lease.domain_id, lease, tuple(added))
    from pneu_twin.domain import CLAIMED_DOMAIN_ENV
    domain_id = int(os.environ.get('ROS_DOMAIN_ID', '0') or 0)
    # a parent that claimed the domain for this run (pneu doe) says so
    return DomainChoice(domain_id, claimed_by_parent=os.environ.get(CLAIMED_DOMAIN_ENV)
                        == str(domain_id))



def conflict_report(launcher, domain_id: int) -> str | None:
    """One line when a node stopped because another twin shares the domain."""
    from pneu_control.graph_guard import CONFLICT_EXIT
    who = [n.name for n in launcher.nodes.values() if n.returncode == CONFLICT_EXIT]
    return conflict_line(domain_id, who) if who else None


def conflict_line(domain_id: int, who) -> str:
    """The one line of a run void because another twin shares the domain.

    :param who: names of the nodes that found the rival.
    """
    return (f'[launch] error: another twin graph shares ROS_DOMAIN_ID {domain_id} '
            f'(seen by {", ".join(who)}); its data and ours are mixed, this run is void: '
            'stop the other one or set a free ROS_DOMAIN_ID')


# A lock-step setpoint applies from state 0; it is stamped 1 ns, the first instant on
# the run's clock, because a zero stamp means "unstamped" in ROS (see bag.reader).
FIRST_INSTANT_NS = 1


def run(args: argparse.Namespace) -> int:
    from pneu_twin.launcher import Launcher, LatchedSetpoint, graph_for_params
    from pneu_twin.model.params import ParameterError, load_params
    from pneu_twin.commands.setpoint import check_setpoint
    from pneu_control.runtime import STOP_HUNG_EXIT

    try:
        params = load_params(args.params)
    except ParameterError as error:
        raise UsageError(str(error)) from None
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise UsageError(f'--duration {args.duration!r} must be a positive number of seconds')
    if args.setpoint is not None:
        check_setpoint(repr(args.setpoint), args.params)
    if args.record is not None:
        # Before the graph starts: a bag that cannot be written must not cost a run.
        from pneu_twin.bag.writer import MIN_FREE_BYTES_FOR_A_BAG, OutputPathError, check_writable
        try:
            check_writable(args.record, option='--record', overwrite=False,
                           min_free_bytes=MIN_FREE_BYTES_FOR_A_BAG)
        except OutputPathError as error:
            raise UsageError(str(error)) from None
    # callers that build their own Namespace (pneu demo) have no view
    view = view_spec(args) if getattr(args, 'view', None) is not None else None
    if view is not None and getattr(args, 'composed', False):
        # the view's server threads beside one executor are untested: not offered yet
        raise UsageError('--view runs with one process per node only: drop --composed')
    scenario = bool(args.sim_time and args.setpoint is not None and args.duration is not None)
    domain = claim_domain_if_unset(scenario)
    domain_id = domain.domain_id
    if not domain.claimed:
        from pneu_control.graph_guard import probe_domain
        present = probe_domain()
        if present:
            topic, node = present[0]
            print(f'[launch] error: ROS_DOMAIN_ID {domain_id} already has a twin graph '
                  f'(node {node} publishes {topic}); stop it or set a free ROS_DOMAIN_ID',
                  flush=True)
            return 1
    print(f'[launch] ROS_DOMAIN_ID {domain_id}' + (' (claimed: free)' if domain.claimed else ''),
          flush=True)
    specs = graph_for_params(params, args.params, sim_time=args.sim_time,
                             duration_s=args.duration or 0.0,
                             wait_for_setpoint=args.sim_time and args.setpoint is not None,
                             record=args.record, plant_parameters={'period_s': args.period},
                             # the view's state taps count as subscribers: wait for them too,
                             # so they never stand in for a recorder that is still starting
                             extra_state_subscribers=0 if view is None else 1)
    if view is not None:
        specs.append(view)
    if getattr(args, 'composed', False):    # callers with their own Namespace (pneu demo): processes
        try:
            return run_composed_graph(args, specs, domain)
        finally:
            domain.release()
    launcher = Launcher(out=sys.stdout)
    setpoint = None
    previous = {s: signal.signal(s, _raise_stop) for s in EXIT_SIGNALS}
    status = 0
    try:
        launcher.start(specs)
        if args.setpoint is not None:
            setpoint = LatchedSetpoint(args.setpoint, node_name='pneu_launch_setpoint',
                                       stamp_ns=FIRST_INSTANT_NS if args.sim_time else None)
            print(f'[launch] setpoint {args.setpoint:g} m published (latched)', flush=True)
        outcome = launcher.wait(until='plant')
        conflict = conflict_report(launcher, domain_id)
        if conflict:
            print(conflict, flush=True)
            status = 1
        elif outcome == 'died':
            for node in launcher.died():
                print(f'[launch] {node.name} died (exit status {node.returncode})', flush=True)
            status = 1
        elif launcher['plant'].returncode not in (0, STOP_HUNG_EXIT):
            print(f"[launch] plant exited with status {launcher['plant'].returncode}", flush=True)
            status = 1
        else:
            print('[launch] scenario done; stopping the other nodes', flush=True)
    except KeyboardInterrupt as stop:
        print('[launch] interrupted; stopping the nodes', flush=True)
        status = stop.status if isinstance(stop, Stop) else 130
    finally:
        # a second signal during the orderly stop must not cut it short
        for signum in EXIT_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)
        codes = launcher.stop()
        if setpoint is not None:
            setpoint.close()
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        domain.release()
    if status == 0:
        conflict = conflict_report(launcher, domain_id)   # found while stopping
        if conflict:
            print(conflict, flush=True)
            return 1
    for name, rc in codes.items():
        if rc == STOP_HUNG_EXIT:
            # its work was done when it was asked to stop; only its ROS clean-up hung
            print(f'[launch] warning: {name} hung in its ROS clean-up after the stop and ended '
                  'without it (its stacks are in the log above)', flush=True)
    bad = {name: rc for name, rc in codes.items()
           if rc not in (0, None, STOP_HUNG_EXIT) and status < 128}
    if bad and status == 0:
        print(f'[launch] nodes exited with errors: {bad}', flush=True)
        status = 1
    return status


def run_composed_graph(args: argparse.Namespace, specs, domain: DomainChoice) -> int:
    """``--composed``: the same nodes in this process (:mod:`pneu_twin.composed`); the
    same lines and exit statuses as the processes' launcher."""
    import os
    from pneu_twin.composed import DEFAULT_EXECUTOR, EXECUTORS, run_composed

    executor = getattr(args, 'executor', None)
    if executor not in (None, *EXECUTORS):
        raise UsageError(f'--executor {executor!r} must be one of {", ".join(EXECUTORS)}')

    # node logs on stdout, like the launcher's merged child output (read at rclpy.init)
    os.environ.setdefault('RCUTILS_LOGGING_USE_STDOUT', '1')
    os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    started = (lambda: print(f'[launch] setpoint {args.setpoint:g} m published (latched)',
                             flush=True)) if args.setpoint is not None else None
    outcome = run_composed(specs, setpoint_m=args.setpoint,
                           setpoint_stamp_ns=FIRST_INSTANT_NS if args.sim_time else None,
                           executor=executor or DEFAULT_EXECUTOR, on_started=started)
    for line in outcome.errors:
        print(f'[launch] {line}', flush=True)
    if outcome.ended == 'conflict':
        print(conflict_line(domain.domain_id, outcome.conflicts), flush=True)
        return 1
    if outcome.ended == 'stopped':
        print('[launch] interrupted; stopping the nodes', flush=True)
        return 129 if outcome.signum == signal.SIGHUP else 130
    if outcome.ended == 'done':
        print('[launch] scenario done; stopping the other nodes', flush=True)
        return 0
    return 1
