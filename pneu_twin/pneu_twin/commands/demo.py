"""Run the main job: the full ROS graph on a 0 -> 100 mm step, recorded and analysed.

Plant, both controllers, the splitter and the recorder run as separate processes
in lock-step sim time (the paper preset, 5 s); the run is recorded to MCAP, read
back by the ROS-free reader, analysed (settling time and the other figures), and
the Fig. 3 plot is drawn.  As a check of the twin itself, the same step is also
simulated offline and the two are compared sample by sample.
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path

# out/ is not tracked: a demo run leaves the checkout clean (bags/ ships a reference run)
DEFAULT_OUT = Path('out/demo')
SETPOINT_M = 0.1
DURATION_S = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--out', type=Path, default=DEFAULT_OUT,
                        help=f'folder for the bag, the figures and the plot (default {DEFAULT_OUT})')
    parser.add_argument('--name', default='demo-step',
                        help='file name stem (default demo-step): NAME.mcap, NAME.json, NAME.png')


def _isolate() -> None:
    """Run in a ROS domain of our own unless the user chose one."""
    if 'ROS_DOMAIN_ID' not in os.environ:
        from ..domain import claim_domain
        lease = claim_domain()
        os.environ.update(lease.env())
        _isolate.lease = lease   # hold the claim for the life of the process


def run(args: argparse.Namespace) -> int:
    from pneu_control.contract import CONTROL_PERIOD_S

    from . import analyse, launch
    from ..analysis import analyse_run
    from ..bag import read_run
    from ..model.closed_loop import StepScenario, position_gap, simulate
    from ..model.params import load_params

    if not args.out.is_dir():
        args.out.mkdir(parents=True)
    bag = args.out / f'{args.name}.mcap'
    if bag.exists():
        bag.unlink()   # the demo re-records its own bag
    _isolate()
    print(f'pneu demo: ROS graph in lock-step sim time, 0 -> {SETPOINT_M * 1e3:.0f} mm, '
          f'paper preset, {DURATION_S:g} s, recorded to {bag}', flush=True)
    status = launch.run(argparse.Namespace(sim_time=True, params='paper', setpoint=SETPOINT_M,
                                           duration=DURATION_S, record=str(bag),
                                           period=CONTROL_PERIOD_S))
    if status != 0:
        print(f'pneu demo: the graph run failed (status {status})')
        return status
    print(f'\npneu demo: analysis of {bag}', flush=True)
    status = analyse.run(argparse.Namespace(bag=bag, json=False, plot=args.out / f'{args.name}.png',
                                            band=0.02))
    if status != 0:
        return status
    recorded = read_run(bag)
    (args.out / f'{args.name}.json').write_text(analyse_run(recorded).to_json() + '\n')

    offline = simulate(load_params('paper'), StepScenario(SETPOINT_M, DURATION_S))
    n = len(offline.t_s)
    if len(recorded.a.t_s) != n or len(recorded.b.t_s) != n:
        print(f'pneu demo: error: the bag holds {len(recorded.a.t_s)} states of A and '
              f'{len(recorded.b.t_s)} of B; the run had {n}')
        return 1
    gap_m = position_gap(recorded, offline).max_m
    print(f'\npneu demo: graph vs offline simulation of the same step: '
          f'largest position difference {gap_m * 1e3:.3g} mm over {n} samples')
    print(f'pneu demo: wrote {bag}, {args.out / (args.name + ".json")}, '
          f'{args.out / (args.name + ".png")}')
    return 0 if gap_m <= 1e-9 else 1
