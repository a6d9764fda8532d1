"""Run the Taguchi L9 study of the cylinder sizes through the ROS graph.

The nine trials of the L9(3^4) array (pyDOE3, the paper's Table III order) each run
as a 0 -> 100 mm step in lock-step sim time through the whole graph, recorded to
DIR/trial-N.mcap and analysed from the bag; then the Taguchi analysis, a
confirmation run at the predicted optimum (through the graph), the full-factorial
check (81 offline runs) and a comparison of every graph run with the offline
simulation of the same sizes.  Writes DIR/trials.csv (the `pneu taguchi` layout),
DIR/study.json, DIR/report.md and DIR/main-effects.png; prints the report (or the
JSON with --json); progress goes to stderr.

Each graph runs composed (its nodes in one process, one executor: `pneu launch
--composed`), forked per trial from one warm worker process (no start-up per
trial); --processes runs one process per node instead (the same bags).
Trials run up to --jobs at a time, each graph in its own ROS_DOMAIN_ID.  Rerun with
the same DIR to resume: a trial whose bag and result match its parameters is not run
again.  A trial that does not settle within the run counts as the run duration
(censored, flagged).  Exit status 1 if any run failed (the others still run; no
analysis without all nine), 2 for bad options.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from pneu_twin.commands.usage import UsageError
from pneu_twin.cpus import available_cpus

MAX_JOBS = 9    # the L9's trials: more jobs than trials would only idle

if TYPE_CHECKING:
    from pneu_twin.study.doe_worker_pool import WorkerPool

DEFAULT_OUT = Path('study')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--out', type=Path, default=DEFAULT_OUT, metavar='DIR',
                        help=f'study folder (default {DEFAULT_OUT}); reused to resume')
    parser.add_argument('--json', action='store_true', help='print study.json instead of the report')
    parser.add_argument('--jobs', type=int, default=None, metavar='N',
                        help='trials run in parallel (default: the CPUs available, at most '
                             f'{MAX_JOBS}); each graph is one process; the same results')
    parser.add_argument('--processes', action='store_true',
                        help='run each graph as one process per node (as `make demo`) instead '
                             'of composed in one process; the same bags')
    parser.add_argument('--params', default='paper', metavar='FILE',
                        help="base parameters: preset name or YAML file (default 'paper'); "
                             'the L9 levels replace its four sizes')
    parser.add_argument('--duration', type=float, default=5.0, metavar='S',
                        help='plant time of each run [s] (default 5)')
    parser.add_argument('--setpoint', type=float, default=0.1, metavar='M',
                        help='step size [m] (default 0.1)')
    parser.add_argument('--no-confirm', action='store_true',
                        help='skip the confirmation run at the predicted optimum')
    parser.add_argument('--no-factorial', action='store_true',
                        help='skip the 81-run offline full-factorial check')
    # For tests and quick looks: a subset of trials gives no analysis.
    parser.add_argument('--trials', default=None, help=argparse.SUPPRESS)
    # The benchmark's baseline: each composed graph in a child process of its own, as
    # before the long-lived workers (issue 12).
    parser.add_argument('--process-per-trial', action='store_true', help=argparse.SUPPRESS)
    # The benchmark's other comparison: a worker takes one trial at a time (no start-up of
    # the next graph while one steps), as before issue 12's last step.
    parser.add_argument('--no-overlap', action='store_true', help=argparse.SUPPRESS)


def _trial_numbers(text: str | None) -> tuple[int, ...] | None:
    if text is None:
        return None
    try:
        numbers = tuple(sorted({int(item) for item in text.split(',') if item.strip()}))
    except ValueError:
        raise UsageError(f'--trials {text!r} must be trial numbers 1-9, e.g. 1,2,3') from None
    if not numbers or not all(1 <= n <= 9 for n in numbers):
        raise UsageError(f'--trials {text!r} must be trial numbers 1-9, e.g. 1,2,3')
    return numbers


def _check_options(args: argparse.Namespace) -> None:
    """The options' own ranges (cheap: before anything starts)."""
    if args.jobs is None:
        # one graph per core: the trials' results do not depend on it (tested), only the
        # time.  From pneu_twin.cpus, not the calibration package, whose import
        # (scipy.optimize, numba, ...) took up to 37 s before the workers could even start.
        args.jobs = min(available_cpus(), MAX_JOBS)
    if not 1 <= args.jobs <= MAX_JOBS:
        raise UsageError(f'--jobs {args.jobs} is outside the allowed range [1, {MAX_JOBS}]')
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise UsageError(f'--duration {args.duration!r} must be a positive number of seconds')
    if not math.isfinite(args.setpoint) or args.setpoint <= 0:
        raise UsageError(f'--setpoint {args.setpoint!r} must be a positive number of metres')
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f'--out {args.out} exists and is not a folder')


def _check_params(args: argparse.Namespace) -> None:
    """The base parameters and every L9 trial's reach of the setpoint (imports the
    model's parameters and the size tables: about 0.5 s)."""
    from pneu_twin.model.params import ParameterError, load_params
    from pneu_twin.study.sizes import l9_param_sets

    try:
        sets = l9_param_sets(load_params(args.params))
    except ParameterError as error:
        raise UsageError(str(error)) from None
    for params in sets:   # the shortest strokes bound the reachable step
        splitter = params.splitter()
        try:
            splitter.check(args.setpoint)
        except ValueError as error:
            raise UsageError(f'--setpoint: {error} m ({params.name})') from None


def _clock(seconds: float | None) -> str:
    if seconds is None:
        return '?'
    minutes, secs = divmod(int(round(seconds)), 60)
    return f'{minutes}:{secs:02d}'


class _ProgressLine:
    """Progress on stderr: one rewritten line on a terminal, one line per event otherwise."""

    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()

    def __call__(self, progress) -> None:
        last = progress.last
        if last is not None and not last.ok:
            self._line(f'pneu doe: {last.key} FAILED: {last.error}', final=True)
        what = ''
        if last is not None and last.ok:
            what = (f'; {last.key}: ' + (f'settled in {last.settling_time_s:.3f} s'
                                         if last.settled else 'not settled')
                    + (' (resumed)' if last.resumed else ''))
        failed = f', {progress.failed} failed' if progress.failed else ''
        self._line(f'pneu doe: {progress.done}/{progress.total} trials done{failed}, elapsed '
                   f'{_clock(progress.elapsed_s)}, left ~{_clock(progress.left_s)}{what}',
                   final=progress.done == progress.total)

    def stage(self, text: str) -> None:
        self._line(f'pneu doe: {text}', final=True)

    def _line(self, text: str, final: bool) -> None:
        if self.tty:
            print('\r\033[K' + text, end='\n' if final else '', file=sys.stderr, flush=True)
        else:
            print(text, file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    _check_options(args)
    trials = _trial_numbers(args.trials)
    from pneu_twin.study.doe_trials import unfinished
    from pneu_twin.study.doe_worker_pool import WorkerPool
    from pneu_twin.study.doe_workers import PIPELINE_DEPTH

    with WorkerPool(args.jobs, depth=1 if args.no_overlap else PIPELINE_DEPTH) as pool:
        if not (args.processes or args.process_per_trial):
            # the worker's start-up (seconds) overlaps this process's imports and checks
            keys = [f'trial-{n}' for n in (trials or range(1, 10))]
            pool.prestart(unfinished(args.out, keys))
        _check_params(args)
        return _run(args, trials, pool)


def _run(args: argparse.Namespace, trials: tuple[int, ...] | None, pool: WorkerPool) -> int:
    from pneu_twin.model.closed_loop import StepScenario
    from pneu_twin.study.doe_study import StudyConfig, run_study

    config = StudyConfig(out=args.out, params=args.params,
                         scenario=StepScenario(args.setpoint, args.duration), jobs=args.jobs,
                         trials=trials, confirm=not args.no_confirm,
                         factorial=not args.no_factorial, composed=not args.processes,
                         per_trial_process=args.process_per_trial)
    progress = _ProgressLine()
    progress.stage(f'L9 study in {args.out}: {len(trials) if trials else 9} trials through the '
                   f'{"graph (a process per node)" if args.processes else "composed graph"}, '
                   f'{args.duration:g} s each, {args.jobs} at a time')
    result = run_study(config, on_progress=progress, on_stage=progress.stage, pool=pool)
    if args.json:
        print((args.out / 'study.json').read_text(), end='')
    else:
        print((args.out / 'report.md').read_text(), end='')
    for line in result.failures:
        print(f'pneu doe: FAILED {line}', file=sys.stderr)
    if not result.complete:
        print('pneu doe: the design is incomplete: no Taguchi analysis', file=sys.stderr)
    print(f'pneu doe: wrote {args.out}/trials.csv, study.json, report.md'
          + (', main-effects.png' if result.analysis is not None else ''), file=sys.stderr)
    return 0 if result.ok else 1
