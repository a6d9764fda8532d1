"""Analyse a recorded run: settling time and the other step figures of every setpoint change.

Reads an MCAP bag (``pneu record``, ``ros2 bag record -s mcap``, or any rosbag2-layout
MCAP file or bag folder), finds every change of ``/pneu/setpoint`` and prints, per step,
the figures of cylinder A, cylinder B and the total X = x_a + x_b (MATLAB ``stepinfo``
definitions; times from the setpoint change).
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from pneu_twin.analysis import DEFAULT_BAND, analyse_run, format_table
from pneu_twin.analysis.bag_analysis import analyse_bag
from pneu_twin.bag import BagError, read_run
from pneu_twin.commands.usage import UsageError
from pneu_twin.commands.output import check_output_file


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag', type=Path, help='.mcap file or rosbag2 bag folder')
    parser.add_argument('--json', action='store_true',
                        help='print the figures as JSON (SI units) instead of a table')
    parser.add_argument('--plot', type=Path, metavar='PNG',
                        help='also draw positions, band, settling and pressures to PNG')
    parser.add_argument('--band', type=float, default=DEFAULT_BAND,
                        help='settling band, fraction of each step\'s size, in (0, 1) '
                             f'(default {DEFAULT_BAND})')


def run(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.band) and 0.0 < args.band < 1.0):
        raise UsageError(f'--band must be in (0, 1), a fraction of the step size; '
                         f'got {args.band:g}')
    check_output_file(args.plot, '--plot')
    try:
        if args.plot is None:
            # Streamed step by step: memory does not grow with the bag.
            recorded, analysis = None, analyse_bag(args.bag, band=args.band)
        else:
            # The plot draws the whole run, so it is read whole.
            recorded = read_run(args.bag)
            analysis = analyse_run(recorded, band=args.band)
    except BagError as error:
        print(f'pneu analyse: error: {error}', file=sys.stderr)
        return 1
    print(analysis.to_json() if args.json else format_table(analysis))
    if analysis.truncated:
        print(f'pneu analyse: warning: {args.bag} is truncated; analysed what was readable',
              file=sys.stderr)
    if analysis.tail is not None and analysis.tail.status == 'incomplete':
        print(f'pneu analyse: warning: {args.bag}: {analysis.tail.line}', file=sys.stderr)
    if recorded is not None:
        from pneu_twin.run_plot import plot_run   # matplotlib only when plotting
        try:
            written = plot_run(recorded, analysis, args.plot)
        except OSError as error:
            print(f'pneu analyse: error: cannot write {args.plot}: {error.strerror or error}',
                  file=sys.stderr)
            return 1
        # Keep stdout pure JSON under --json.
        print(f'plot written to {written}', file=sys.stderr if args.json else sys.stdout)
    return 0
