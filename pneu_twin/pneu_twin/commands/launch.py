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

from pneu_control.contract import CONTROL_PERIOD_S
from pneu_twin.commands.usage import UsageError
from pneu_twin.composed_spin import EXECUTORS
from pneu_twin.graph_wiring import VIEW_MODULE, NodeSpec

VIEW_PORT = 8765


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
    parser.add_argument('--period', type=float, default=CONTROL_PERIOD_S, metavar='S',
                        help=f'control period [s] (default {CONTROL_PERIOD_S:g})')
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


def view_spec(args: argparse.Namespace) -> NodeSpec:
    """The view node of ``--view`` (the port checked free first, so a taken one costs no run)."""
    import socket

    if not 0 <= args.view <= 65535:
        raise UsageError(f'--view {args.view} is outside the allowed range [0, 65535]')
    try:
        with socket.create_server((args.view_host, args.view)):
            pass
    except OSError as error:
        raise UsageError(f'--view {args.view}: cannot serve on {args.view_host}:{args.view} '
                         f'({error.strerror or error})') from None
    return NodeSpec('view', VIEW_MODULE,
                    {'host': args.view_host, 'port': args.view, 'preset': args.params,
                     'use_sim_time': bool(args.sim_time)})


def run(args: argparse.Namespace) -> int:
    from pneu_twin.commands.setpoint import check_setpoint
    from pneu_twin.domain import claim_domain_if_unset
    from pneu_twin.graph_run import FIRST_INSTANT_NS, run_graph
    from pneu_twin.graph_wiring import graph_for_params
    from pneu_twin.model.params import ParameterError, load_params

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
    # callers that build their own Namespace (pneu demo) have no view and run processes
    view = view_spec(args) if getattr(args, 'view', None) is not None else None
    composed = bool(getattr(args, 'composed', False))
    if view is not None and composed:
        # the view's server threads beside one executor are untested: not offered yet
        raise UsageError('--view runs with one process per node only: drop --composed')
    executor = getattr(args, 'executor', None)
    if executor not in (None, *EXECUTORS):
        raise UsageError(f'--executor {executor!r} must be one of {", ".join(EXECUTORS)}')
    scenario = bool(args.sim_time and args.setpoint is not None and args.duration is not None)
    domain = claim_domain_if_unset(scenario)
    try:
        if not domain.claimed:
            from pneu_control.graph_guard import probe_domain
            present = probe_domain()
            if present:
                topic, node = present[0]
                print(f'[launch] error: ROS_DOMAIN_ID {domain.domain_id} already has a twin '
                      f'graph (node {node} publishes {topic}); stop it or set a free '
                      'ROS_DOMAIN_ID', flush=True)
                return 1
        print(f'[launch] ROS_DOMAIN_ID {domain.domain_id}'
              + (' (claimed: free)' if domain.claimed else ''), flush=True)
        specs = graph_for_params(params, args.params, sim_time=args.sim_time,
                                 duration_s=args.duration or 0.0,
                                 wait_for_setpoint=args.sim_time and args.setpoint is not None,
                                 record=args.record, plant_parameters={'period_s': args.period},
                                 # the view's state taps count as subscribers: wait for them
                                 # too, so they never stand in for a recorder still starting
                                 extra_state_subscribers=0 if view is None else 1)
        if view is not None:
            specs.append(view)
        return run_graph(specs, domain_id=domain.domain_id, setpoint_m=args.setpoint,
                         setpoint_stamp_ns=FIRST_INSTANT_NS if args.sim_time else None,
                         composed=composed, executor=executor)
    finally:
        domain.release()
