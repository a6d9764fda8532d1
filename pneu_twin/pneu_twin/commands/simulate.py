"""Simulate a setpoint step offline (no ROS) and print its step-response figures.

The closed loop is the one the ROS graph runs in lock-step: the same splitter,
P controllers and plant core.  Figures follow `pneu analyse` (same JSON layout).
"""
from __future__ import annotations

import argparse
import time

from .usage import UsageError
from .output import check_output_file
from ..model.closed_loop import SimulationResult, StepScenario, simulate
from ..model.params import ParameterError, PlantParams, load_params
from ..model.plant import DEFAULT_PERIOD_S


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--params', default='paper', metavar='FILE',
                        help='preset name or YAML parameter file (default: paper)')
    parser.add_argument('--setpoint', type=float, default=0.1, metavar='M',
                        help='total setpoint X after the step [m] (default 0.1)')
    parser.add_argument('--duration', type=float, default=5.0, metavar='S',
                        help='simulated time [s] (default 5)')
    parser.add_argument('--band', type=float, default=0.02,
                        help='settling band as a fraction of the step, in (0, 1) (default 0.02)')
    parser.add_argument('--json', action='store_true', help='print the figures as JSON')
    parser.add_argument('--plot', metavar='PNG', help='draw the Fig. 3 plot to this file')


def load_or_refuse(source: str) -> PlantParams:
    try:
        return load_params(source)
    except ParameterError as error:
        raise UsageError(f'--params: {error}') from None


def run_scenario(params: PlantParams, setpoint_m: float, duration_s: float) -> SimulationResult:
    try:
        scenario = StepScenario(setpoint_m=setpoint_m, duration_s=duration_s)
        return simulate(params, scenario, period_s=DEFAULT_PERIOD_S)
    except ValueError as error:
        raise UsageError(str(error)) from None


def report(result: SimulationResult, band: float, as_json: bool, plot: str | None,
           wall_s: float) -> None:
    from ..analysis import analyse_run, format_table
    run = result.run()
    analysis = analyse_run(run, band=band)
    if as_json:
        print(analysis.to_json())
    else:
        print(f'offline closed loop, preset {result.params.name!r}: '
              f'{result.scenario.duration_s:g} s simulated in {wall_s:.3f} s wall '
              '(including loading the compiled model)')
        print(format_table(analysis))
    if plot:
        from ..run_plot import plot_run
        plot_run(run, analysis, plot)
        if not as_json:
            print(f'plot: {plot}')


def check_band(band: float) -> None:
    if not 0.0 < band < 1.0:
        raise UsageError(f'--band = {band!r} is outside the allowed range (0, 1)')


def run(args: argparse.Namespace) -> int:
    check_band(args.band)
    check_output_file(args.plot, '--plot')
    params = load_or_refuse(args.params)
    start = time.perf_counter()
    result = run_scenario(params, args.setpoint, args.duration)
    report(result, args.band, args.json, args.plot, time.perf_counter() - start)
    return 0
