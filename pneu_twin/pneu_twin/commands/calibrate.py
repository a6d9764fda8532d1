"""Fit the twin's uncertain parameters to a settling-time table or to recorded steps.

REF is a CSV shaped like the paper's Table IV (P1..P4, settling_time_s; each row
simulated as the 0 -> SETPOINT step at those sizes) or one or more .mcap bags (or
rosbag2 folders) with a setpoint step, whose A and B positions are fitted.  Free
parameters are dotted names (friction.breakaway_n sets both cylinders;
cylinder_a.friction.coulomb_n one; control.gain_v_per_m).  Prints the fitted values,
their uncertainty, the per-item residuals and the parameters the data cannot
determine; --out writes the fitted parameter file (YAML, with provenance).

The simulations run as jobs of the sweep engine (the global-stage starts and the
Jacobians in chunks of points, each local fit from its start as one job): with
neither --workers nor --scheduler in this process (no Dask), --workers N on a local
Dask cluster of N processes, --scheduler ADDRESS on a running one; the fit is
identical to the bit on every engine.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .usage import UsageError
from .engine_options import add_engine_arguments, make_executor
from .output import check_output_file

DEFAULT_FREE = ('friction.breakaway_n', 'friction.coulomb_n', 'control.gain_v_per_m')
# Off: on Table IV, 0.1 saves 15 % of the runs within the benchmark's tolerance, but on
# a smoother residual it ends fits that small steps were still improving.
DEFAULT_MIN_TRIAL_STEP = 0.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--reference', nargs='+', required=True, metavar='REF',
                        help='a Table IV-like CSV, or one or more .mcap bags')
    parser.add_argument('--params', default='paper',
                        help='base parameters: preset name or YAML file (default: paper)')
    parser.add_argument('--free', nargs='+', default=list(DEFAULT_FREE), metavar='NAME',
                        help=f'free parameters (default: {" ".join(DEFAULT_FREE)})')
    parser.add_argument('--bounds', nargs='+', default=[], metavar='NAME=LO:HI',
                        help='override the physical bounds of a free parameter')
    parser.add_argument('--starts', type=int, default=8,
                        help='points of the global stage, the start included (default 8)')
    parser.add_argument('--refine', type=int, default=2,
                        help='best starts refined by least squares (default 2)')
    parser.add_argument('--max-nfev', type=int, default=15,
                        help='residual evaluations per local fit (default 15)')
    parser.add_argument('--jacobian-reuse', type=float, default=0.5, metavar='F',
                        help='keep a local fit\'s Jacobian while the point moved less than F '
                             'of the finite-difference step, in [0, 1] (default 0.5; 0 = a new '
                             'one at every accepted point)')
    parser.add_argument('--refine-within', type=float, default=1.5, metavar='F',
                        help='refine only starts whose RMS is at most F times the best '
                             'start\'s, >= 1 (default 1.5; inf = the --refine best)')
    parser.add_argument('--min-trial-step', type=float, default=DEFAULT_MIN_TRIAL_STEP,
                        metavar='F',
                        help='end a local fit at its last accepted point when its next trial '
                             'moves every parameter by less than F of the finite-difference '
                             f'step, in [0, 1) (default {DEFAULT_MIN_TRIAL_STEP:g}; 0 = never)')
    parser.add_argument('--profile-points', type=int, default=9,
                        help='grid points of each 1-D profile (default 9, 0 = none)')
    parser.add_argument('--full-profiles', action='store_true',
                        help='simulate every grid point of every profile (default: each side '
                             'of a profile walks out from the fit and ends at its first point '
                             'more than one residual variance above the best)')
    parser.add_argument('--setpoint', type=float, default=0.1,
                        help='table: the step of every row [m] (default 0.1)')
    parser.add_argument('--duration', type=float, default=5.0,
                        help='table: simulated time of every row [s] (default 5)')
    parser.add_argument('--band', type=float, default=0.02,
                        help='table: settling band, fraction of the step (default 0.02)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the Latin hypercube')
    parser.add_argument('--out', type=Path, default=None, metavar='YAML',
                        help='write the fitted parameter file here')
    parser.add_argument('--json', action='store_true', help='print the result as JSON')
    parser.add_argument('--jobs', type=int, default=None, metavar='N',
                        help='in this process (no --workers/--scheduler): split each batch of '
                             'simulations over N forked processes (default: the CPUs '
                             'available; 1 = none); the fit is the same to the bit')
    add_engine_arguments(parser)


def _reference(args: argparse.Namespace):
    from ..calibration import bag_reference, table_reference_from_csv
    from ..model.closed_loop import StepScenario
    paths = [Path(p) for p in args.reference]
    for path in paths:
        if not path.exists():
            raise UsageError(f'reference {path} does not exist')
    csvs = [p for p in paths if p.suffix.lower() == '.csv']
    if csvs:
        if len(paths) > 1:
            raise UsageError('--reference takes one CSV table, or bags, not both or several tables')
        if not 0.0 < args.band < 1.0:
            raise UsageError(f'--band {args.band!r} is outside the allowed range (0, 1)')
        try:
            scenario = StepScenario(setpoint_m=args.setpoint, duration_s=args.duration)
        except ValueError as error:
            raise UsageError(str(error)) from None
        return table_reference_from_csv(csvs[0], scenario=scenario, band=args.band)
    bad = [p for p in paths if not (p.suffix.lower() == '.mcap' or p.is_dir())]
    if bad:
        raise UsageError(f'reference {bad[0]}: not a .csv table or an .mcap bag')
    return bag_reference(paths)


def _print_text(result) -> None:
    unit = result.unit
    print(f'reference: {result.reference} ({result.kind}, {len(result.items)} items)')
    print(f'RMS error: {result.rms:.4g} {unit} (start {result.start_rms:.4g} {unit}); '
          f'{result.simulations} simulations in {result.wall_time_s:.1f} s')
    for p in result.parameters:
        print(f'  {p.describe()}')
    for item in result.items:
        figures = ', '.join(f'{k} {v:.4g}' if v is not None else f'{k} none'
                            for k, v in item.figures.items())
        print(f'  {item.label}: rms {item.rms:.4g} {unit}; {figures}')


def run(args: argparse.Namespace) -> int:
    from ..calibration import (CalibrationError, FitOptions, calibrate, parse_bounds,
                               resolve_free, write_preset)
    from ..model.params import ParameterError, load_params
    if args.starts < 1 or args.refine < 0 or args.max_nfev < 1 or args.profile_points < 0:
        raise UsageError('--starts >= 1, --refine >= 0, --max-nfev >= 1 and '
                         '--profile-points >= 0 are needed')
    if not 0.0 <= args.jacobian_reuse <= 1.0:
        raise UsageError(f'--jacobian-reuse {args.jacobian_reuse!r} is outside the allowed '
                         'range [0, 1]')
    if not args.refine_within >= 1.0:
        raise UsageError(f'--refine-within {args.refine_within!r} is outside the allowed '
                         'range: >= 1')
    if not 0.0 <= args.min_trial_step < 1.0:
        raise UsageError(f'--min-trial-step {args.min_trial_step!r} is outside the allowed '
                         'range [0, 1)')
    if args.jobs is not None and args.jobs < 1:
        raise UsageError(f'--jobs {args.jobs!r} is outside the allowed range: >= 1')
    check_output_file(args.out, '--out')    # before a fit of minutes, not after it
    from ..engine.executors import EngineError
    try:
        base = load_params(args.params)
        free = resolve_free(args.free, base, parse_bounds(args.bounds))
        reference = _reference(args)
        options = FitOptions(starts=args.starts, refine=args.refine, max_nfev=args.max_nfev,
                             profile_points=args.profile_points, seed=args.seed,
                             jacobian_reuse=args.jacobian_reuse,
                             refine_within=args.refine_within,
                             min_trial_step=args.min_trial_step,
                             profile_stop=not args.full_profiles)
    except (CalibrationError, ParameterError) as error:
        raise UsageError(str(error)) from None
    except ValueError as error:   # a setpoint the sizes cannot reach, from the batch
        raise UsageError(str(error)) from None
    executor = make_executor(args.workers, args.scheduler)
    if executor.kind != 'in-process':
        print(f'pneu calibrate: on {executor.kind} ({executor.workers} worker(s))',
              file=sys.stderr, flush=True)
    try:
        from ..cpus import available_cpus
        result = calibrate(reference, base, free, options, executor,
                           jobs=args.jobs if args.jobs is not None else available_cpus())
    except ValueError as error:   # a setpoint the sizes cannot reach, from the batch
        raise UsageError(str(error)) from None
    except EngineError as error:
        print(f'pneu calibrate: {error}', file=sys.stderr)
        return 1
    finally:
        executor.close()
    if args.out is not None:
        write_preset(args.out, result)
    if args.json:
        print(result.to_json())
    else:
        _print_text(result)
        if args.out is not None:
            print(f'wrote {args.out}')
    return 0
