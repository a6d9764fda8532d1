"""Compare the twin with the paper's Table IV under every reading of its damaged values.

Each reading (a documented mapping of the lost or damaged values onto parameters:
area unit, exponent of C, gain unit, seal term, valve dead zone, initial pressures;
see pneu_twin.study.fidelity_readings) has its lost friction values fitted to Table IV
inside the physical bounds of its bores, then the nine L9 trials are simulated
offline: settling times of X (2 % band, 5 s, null = not settled), RMS error, Taguchi
optimum, factor ranking, F of P1, stick intervals, plausibility.  Without --reading
every reading runs, plus a regime map of the P1 effect (minutes); with --reading only
the named ones (seconds).

Each reading (with its fit) and each regime map is one job of the sweep engine: with
neither --workers nor --scheduler they run in this process (no Dask), --workers N
starts a local Dask cluster of N processes, --scheduler ADDRESS uses a running one.
The results are identical to the bit on every engine.  Finished jobs are kept in
DIR/jobs (--out, default out/fidelity): rerun with the same --out to resume.  Writes
DIR/fidelity.json; a progress bar counting readings and maps goes to stderr.
--jobs N is a deprecated alias: --jobs 1 runs in this process, --jobs N > 1 is
--workers N.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .usage import UsageError
from .engine_options import ProgressBar, add_engine_arguments, make_executor

DEFAULT_OUT = Path('out/fidelity')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--reading', nargs='+', action='extend', default=[], metavar='NAME',
                        help='run only these readings (default: all, with the regime map); '
                             '--reading list prints the names')
    parser.add_argument('--json', action='store_true', help='print the study as JSON')
    parser.add_argument('--report', metavar='MD', help='write a Markdown report here')
    parser.add_argument('--plot', metavar='PNG', help='draw settling times and regime maps here')
    parser.add_argument('--starts', type=int, default=None,
                        help='global-stage points of each fit (default 12)')
    parser.add_argument('--max-nfev', type=int, default=None,
                        help='residual evaluations of each local fit (default 4)')
    parser.add_argument('--out', type=Path, default=DEFAULT_OUT, metavar='DIR',
                        help=f'output folder (default {DEFAULT_OUT}): DIR/fidelity.json and '
                             'the finished jobs (DIR/jobs), reused to resume')
    engine = add_engine_arguments(parser)
    engine.add_argument('--jobs', type=int, default=None, metavar='N',
                        help='deprecated: --jobs 1 = in this process, --jobs N = --workers N')


def _check_output(option: str, path: str | None, suffix: str) -> None:
    if path is None:
        return
    target = Path(path)
    if target.suffix.lower() != suffix:
        raise UsageError(f'{option} {path!r} must end in {suffix}')
    if not target.parent.resolve().is_dir():
        raise UsageError(f'{option} {path!r}: directory {target.parent} does not exist')


def _progress(line: str) -> None:
    print(f'pneu fidelity: {line}', file=sys.stderr, flush=True)


class _StudyBar:
    """The progress bar (readings and maps done, rate, ETA) and a line per finished job."""

    def __init__(self) -> None:
        import time
        self.began = time.perf_counter()
        self.bar = ProgressBar('fidelity', 'job')

    def __call__(self, progress, item) -> None:
        from ..study.fidelity_regime import RegimeMap
        from ..study.fidelity_runner import progress_line
        if item is None:
            if progress.resumed:
                self.bar.write(f'pneu fidelity: {progress.resumed} of {progress.total} jobs '
                               'resumed from earlier runs')
        elif isinstance(item, RegimeMap):
            self.bar.write(f'pneu fidelity: [{progress.done}/{progress.total}] regime map at '
                           f'{item.area_unit_m2:g} m^2')
        else:
            self.bar.write('pneu fidelity: ' + progress_line(progress.done, progress.total,
                                                             item, self.began))
        self.bar.update(progress.done, progress.total)

    def close(self) -> None:
        self.bar.close()


def _engine(args: argparse.Namespace):
    """The executor of --workers / --scheduler / the deprecated --jobs."""
    workers = args.workers
    if args.jobs is not None:
        _progress(f'--jobs is deprecated: use --workers {args.jobs} (a local Dask cluster), '
                  'or no flag (in this process)' if args.jobs > 1 else
                  '--jobs is deprecated: no flag runs in this process')
        workers = args.jobs if args.jobs > 1 else None
    return make_executor(workers, args.scheduler)


def run(args: argparse.Namespace) -> int:
    from ..study.fidelity_readings import ReadingError, reading_names, select_readings
    if args.reading == ['list']:
        print('\n'.join(reading_names()))
        return 0
    _check_output('--report', args.report, '.md')
    _check_output('--plot', args.plot, '.png')
    from ..study.fidelity_runner import FitBudget
    budget = FitBudget()
    for option, value, low in (('--starts', args.starts, 1), ('--max-nfev', args.max_nfev, 1),
                               ('--jobs', args.jobs, 1)):
        if value is not None and not low <= value <= 1000:
            raise UsageError(f'{option} = {value} is outside the allowed range [{low}, 1000]')
    budget = FitBudget(starts=args.starts or budget.starts,
                       max_nfev=args.max_nfev or budget.max_nfev)
    try:
        readings = select_readings(args.reading)
    except ReadingError as error:
        raise UsageError(str(error)) from None
    from ..study.fidelity_report import markdown_report, plot_study, study_dict, to_json
    from ..study.fidelity_study import run_study
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f'--out {args.out} exists and is not a folder')
    from ..engine.executors import EngineError
    executor = _engine(args)
    _progress(f'{len(readings)} readings{"" if args.reading else " and 2 regime maps"} on '
              f'{executor.kind} ({executor.workers} worker(s)), jobs kept in {args.out}/jobs')
    bar = _StudyBar()
    try:
        study = run_study(readings, budget, with_maps=not args.reading, executor=executor,
                          store=args.out / 'jobs', on_progress=bar)
    except EngineError as error:
        bar.close()
        _progress(str(error))
        return 1
    finally:
        bar.close()
        executor.close()
    results, maps, wall = study.readings, study.maps, study.wall_s
    _progress(f'done in {wall:.0f} s')
    conditions = {'band': 0.02, 'setpoint_m': 0.1, 'duration_s': 5.0,
                  'unsettled_counts_as_s': 5.0, 'fit_starts': budget.starts,
                  'fit_max_nfev': budget.max_nfev}
    document = study_dict(results, maps, wall, conditions)
    document['engine'] = study.engine
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / 'fidelity.json').write_text(to_json(document) + '\n')
    if args.report:
        Path(args.report).write_text(markdown_report(document, results, maps))
    if args.plot:
        plot_study(args.plot, results, maps)
    if args.json:
        print(to_json(document))
    else:
        from ..study.fidelity_report import readings_table
        print('\n'.join(readings_table(results)))
        for r in results:
            print(f'{r.name}: {r.why}')
    return 0
