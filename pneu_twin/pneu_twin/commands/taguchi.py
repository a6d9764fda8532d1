"""Taguchi analysis of a measured L9 table: S/N, response tables, optimum, ANOVA, plot.

Reads one row per trial (levels P1-P4 of the paper's four size parameters, and the
response, by default settling_time_s in seconds; repeated runs as extra columns
settling_time_s_1, settling_time_s_2, ...), analyses it as smaller-is-better and
prints a Markdown report (or JSON with --json).  Try it on the paper's Table IV:
`pneu taguchi --paper-example`.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from pneu_twin.commands.usage import UsageError
from pneu_twin.commands.output import check_output_file

# The study is imported inside run(): `pneu` builds every subcommand's parser at
# start, and statsmodels would add a second to every `pneu` call.


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('table', nargs='?', type=Path, metavar='TABLE.csv',
                        help='CSV: trial (optional), P1, P2, P3, P4 (levels 1-3), and the '
                             'response column(s)')
    parser.add_argument('--paper-example', action='store_true',
                        help="analyse the paper's Table IV shipped with the package instead")
    parser.add_argument('--response', default=None, metavar='NAME',
                        help='response column (repeated runs: NAME_1, NAME_2, ...); '
                             'default settling_time_s')
    parser.add_argument('--unit', default=None,
                        help="the response's unit for the report; default: the text after "
                             "the last '_' of NAME (s for settling_time_s)")
    parser.add_argument('--json', action='store_true',
                        help='print the analysis as JSON instead of the Markdown report')
    parser.add_argument('--report', type=Path, metavar='MD',
                        help='also write the Markdown report here')
    parser.add_argument('--plot', type=Path, metavar='PNG',
                        help='also write the main-effects plot (mean response and mean S/N)')


def _write(path: Path, what: str, write: Callable[[Path], object]) -> None:
    try:
        write(path)
    except OSError as error:
        raise UsageError(f'cannot write the {what} to {path}: {error.strerror or error}') from None


def run(args: argparse.Namespace) -> int:
    from pneu_twin.study.table_csv import (DEFAULT_RESPONSE_NAME, TableError, paper_table_iv_path,
                                           read_taguchi_csv)

    if (args.table is None) == (not args.paper_example):
        raise UsageError('give either TABLE.csv or --paper-example')
    check_output_file(args.report, '--report')
    check_output_file(args.plot, '--plot')
    response_name = args.response or DEFAULT_RESPONSE_NAME
    unit = args.unit if args.unit is not None else (
        response_name.rsplit('_', 1)[1] if '_' in response_name else '')
    try:
        table = read_taguchi_csv(paper_table_iv_path() if args.paper_example else args.table,
                                 response_name)
    except TableError as error:
        raise UsageError(str(error)) from None
    if table.ignored_columns:
        print(f'pneu taguchi: note: ignored column(s) {", ".join(table.ignored_columns)}',
              file=sys.stderr)

    from pneu_twin.study.taguchi_report import format_markdown_report
    from pneu_twin.study.taguchi import analyse_taguchi

    # The reader has already refused everything analyse_taguchi would (levels,
    # responses, orthogonality), so an error from here on is a bug: let it show.
    analysis = analyse_taguchi(table.design_levels, table.responses,
                               response_name=response_name, response_unit=unit)
    report = format_markdown_report(analysis)
    if args.report is not None:
        _write(args.report, 'report', lambda path: path.write_text(report, encoding='utf-8'))
    if args.plot is not None:
        from pneu_twin.study.main_effects_plot import plot_main_effects
        _write(args.plot, 'plot', lambda path: plot_main_effects(analysis, path))
    print(analysis.to_json() if args.json else report, end='\n' if args.json else '')
    return 0
