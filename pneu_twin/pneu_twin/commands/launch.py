"""Start the twin's node graph (plant, two controllers, splitter; recorder on request).

Each node runs in its own process and its log lines are shown prefixed with the
node's name.  Ctrl-C stops all of them (SIGINT, then SIGTERM/SIGKILL after a grace
period).  With --duration the plant stops after that much plant time and the
launcher then stops the rest.  Exit status: 0 when the run ended as asked, 1 when a
node died (or failed to start), 130 after Ctrl-C.

--sim-time runs lock-step: the plant owns /clock and advances only when both
controllers answered; with --setpoint the controllers wait for it, so the step
starts at t = 0 exactly as in the offline simulation.  Without --sim-time the plant
runs in real time at its period.
"""
from __future__ import annotations

import argparse
import math
import signal
import sys

from pneu_twin.cli import UsageError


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


# A lock-step setpoint applies from state 0; it is stamped 1 ns, the first instant on
# the run's clock, because a zero stamp means "unstamped" in ROS (see bag.reader).
FIRST_INSTANT_NS = 1


def run(args: argparse.Namespace) -> int:
    from pneu_twin.launcher import Launcher, LatchedSetpoint, graph_for_params
    from pneu_twin.model.params import ParameterError, load_params
    from pneu_twin.commands.setpoint import check_setpoint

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
    specs = graph_for_params(params, args.params, sim_time=args.sim_time,
                             duration_s=args.duration or 0.0,
                             wait_for_setpoint=args.sim_time and args.setpoint is not None,
                             record=args.record, plant_parameters={'period_s': args.period})
    launcher = Launcher(out=sys.stdout)
    setpoint = None
    previous = signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    status = 0
    try:
        launcher.start(specs)
        if args.setpoint is not None:
            setpoint = LatchedSetpoint(args.setpoint, node_name='pneu_launch_setpoint',
                                       stamp_ns=FIRST_INSTANT_NS if args.sim_time else None)
            print(f'[launch] setpoint {args.setpoint:g} m published (latched)', flush=True)
        outcome = launcher.wait(until='plant')
        if outcome == 'died':
            for node in launcher.died():
                print(f'[launch] {node.name} died (exit status {node.returncode})', flush=True)
            status = 1
        elif launcher['plant'].returncode != 0:
            print(f"[launch] plant exited with status {launcher['plant'].returncode}", flush=True)
            status = 1
        else:
            print('[launch] scenario done; stopping the other nodes', flush=True)
    except KeyboardInterrupt:
        print('[launch] interrupted; stopping the nodes', flush=True)
        status = 130
    finally:
        codes = launcher.stop()
        if setpoint is not None:
            setpoint.close()
        signal.signal(signal.SIGTERM, previous)
    bad = {name: rc for name, rc in codes.items() if rc not in (0, None) and status != 130}
    if bad and status == 0:
        print(f'[launch] nodes exited with errors: {bad}', flush=True)
        status = 1
    return status
