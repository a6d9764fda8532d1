"""Robust design of the cylinder sizes: the L9 of the sizes under an outer array of noise.

Every trial of the inner array (the four sizes of Table II, L9 as the paper) runs
under every condition of the outer array (noise factors from --noise: load mass,
supply pressure, friction scale, move length; default presets/noise/default.yaml),
offline, each run a 0 -> move step analysed as `pneu simulate` does (settling time
of X, --band).  Then smaller-is-better S/N over the outer runs, mean and spread,
response tables, ANOVA of S/N and of the mean, the robust optimum (highest S/N),
the fastest-on-average sizes, and confirmation runs of those and of the paper's
nominal optimum (3312) under every noise condition.  A run that does not settle
within --duration counts as the duration (censored, flagged).

Runs are batched into tasks; with neither --workers nor --scheduler they run in
this process (no Dask), --workers N starts a local Dask cluster of N processes,
--scheduler ADDRESS uses a running one (`dask scheduler`, and `dask worker ADDRESS`
on each machine with this checkout bootstrapped and scripts/env.sh sourced).  The
results are identical to the bit on every engine.  Finished tasks are kept in
DIR/tasks: rerun with the same --out to resume.  Writes DIR/robust.json and
DIR/report.md; prints the report (or the JSON with --json); progress on stderr.
With --graph every run goes through the composed ROS graph in lock-step sim time
instead (recorded to DIR/graph, analysed from its bag; --workers N runs N graphs at
once); lock-step graph runs equal the offline ones (positions to the bit, settling
instants to the nanosecond).
Exit status 1 if the engine failed, 2 for bad options.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pneu_twin.commands.usage import UsageError
from pneu_twin.commands.engine_options import add_engine_arguments, make_executor

DEFAULT_OUT = Path('out/robust')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--params', default='paper', metavar='FILE',
                        help="base parameters: preset name or YAML file (default 'paper')")
    parser.add_argument('--noise', default='default', metavar='FILE',
                        help='noise factors: preset name (presets/noise/NAME.yaml) or YAML '
                             'file (default: default)')
    parser.add_argument('--inner', default='L9', metavar='L9', help='inner array (L9)')
    parser.add_argument('--outer', default='L9', metavar='L4|L8|L9',
                        help='outer array of the noise factors (default L9)')
    parser.add_argument('--duration', type=float, default=5.0, metavar='S',
                        help='simulated time of every run [s] (default 5)')
    parser.add_argument('--band', type=float, default=0.02,
                        help='settling band as a fraction of the move, in (0, 1) (default 0.02)')
    parser.add_argument('--out', type=Path, default=DEFAULT_OUT, metavar='DIR',
                        help=f'output folder (default {DEFAULT_OUT}); reused to resume')
    parser.add_argument('--json', action='store_true', help='print robust.json, not the report')
    parser.add_argument('--report', metavar='MD', help='also write the report here')
    parser.add_argument('--plot', metavar='PNG', help='S/N and mean main effects, side by side')
    add_engine_arguments(parser)
    parser.add_argument('--batch-size', type=int, default=None, metavar='N',
                        help='runs per task (default 9)')
    parser.add_argument('--no-confirm', action='store_true',
                        help='skip the confirmation runs')
    parser.add_argument('--graph', action='store_true',
                        help='run every run through the composed ROS graph (lock-step, '
                             'recorded to DIR/graph); --workers N: N graphs at once')


class _Bars:
    """A tqdm bar per stage on stderr, counting runs, with rate and ETA."""

    def __init__(self) -> None:
        self.stage = None
        self.bar = None

    def __call__(self, stage: str, progress) -> None:
        from tqdm import tqdm

        if stage != self.stage:
            self.close()
            self.stage = stage
            self.bar = tqdm(total=progress.total, initial=progress.done, unit='run', desc=stage,
                            file=sys.stderr, dynamic_ncols=True, mininterval=0.5)
            if progress.resumed:
                self.bar.write(f'pneu robust: {stage}: {progress.resumed} of {progress.total} '
                               'runs resumed from earlier tasks', file=sys.stderr)
        self.bar.update(progress.done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _config(args: argparse.Namespace):
    from pneu_twin.engine.tasks import DEFAULT_BATCH_SIZE
    from pneu_twin.study.robust_study import RobustConfig

    if args.workers is not None and args.workers < 1:
        raise UsageError(f'--workers {args.workers} must be at least 1')
    batch = DEFAULT_BATCH_SIZE if args.batch_size is None else args.batch_size
    if batch < 1:
        raise UsageError(f'--batch-size {batch} must be at least 1')
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f'--out {args.out} exists and is not a folder')
    return RobustConfig(params=args.params, noise=args.noise, inner=args.inner,
                        outer=args.outer, duration_s=args.duration, band=args.band,
                        out=args.out, batch_size=batch, confirm=not args.no_confirm)


def _executor(args: argparse.Namespace):
    if args.graph:
        from pneu_twin.engine.graph import GRAPH_BAND, GraphExecutor
        if args.scheduler is not None:
            raise UsageError('--graph runs the graphs on this machine; it does not take '
                             '--scheduler')
        if args.band != GRAPH_BAND:
            raise UsageError(f'--graph analyses its bags with --band {GRAPH_BAND}; got '
                             f'{args.band!r}')
        return GraphExecutor(args.out / 'graph', args.workers or 1)
    return make_executor(args.workers, args.scheduler)


def run(args: argparse.Namespace) -> int:
    from pneu_twin.engine.executors import EngineError
    from pneu_twin.model.params import ParameterError
    from pneu_twin.study.robust_noise import NoiseError
    from pneu_twin.study.robust_report import format_robust_report
    from pneu_twin.study.robust_study import plan_study, run_robust

    config = _config(args)
    try:
        plan = plan_study(config)
    except ParameterError as error:
        raise UsageError(f'--params: {error}') from None
    except NoiseError as error:
        raise UsageError(str(error)) from None
    bars = _Bars()
    executor = _executor(args)
    store = getattr(executor, 'store_name', 'tasks')
    print(f'pneu robust: {len(plan.design)} x {len(plan.conditions)} runs of '
          f'{config.duration_s:g} s on {executor.kind} ({executor.workers} worker(s)), '
          f'tasks kept in {config.out}/{store}', file=sys.stderr)
    try:
        result = run_robust(config, executor, plan, on_progress=bars)
    except EngineError as error:
        bars.close()
        print(f'pneu robust: {error}', file=sys.stderr)
        return 1
    finally:
        bars.close()
        executor.close()
    config.out.mkdir(parents=True, exist_ok=True)
    text = json.dumps(result.to_dict(), indent=2, allow_nan=False) + '\n'
    report = format_robust_report(result)
    (config.out / 'robust.json').write_text(text)
    (config.out / 'report.md').write_text(report, encoding='utf-8')
    if args.report:
        Path(args.report).write_text(report, encoding='utf-8')
    if args.plot:
        from pneu_twin.study.robust_plot import plot_robust_effects
        plot_robust_effects(result, args.plot)
    print(text if args.json else report, end='')
    print(f'pneu robust: wrote {config.out}/robust.json, report.md'
          + (f', {args.report}' if args.report else '') + (f', {args.plot}' if args.plot else ''),
          file=sys.stderr)
    return 0
