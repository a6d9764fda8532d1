"""The `pneu` command: the front door for users without `ros2`.

A thin face over the cores, readers and launchers: it parses arguments, calls
them, and prints.  Each subcommand lives in its own module under
``pneu_twin.commands`` and registers itself in :data:`COMMANDS`.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from importlib import import_module

# name -> (module under pneu_twin.commands, one-line help); each module defines
# `add_arguments(parser)` and `run(args) -> int`.  Only the module of the command
# given is imported: `pneu setpoint` must not pay for numba, scipy and matplotlib
# (seconds of CPU on a loaded machine) that other commands need.
COMMANDS: dict[str, tuple[str, str]] = {
    'setpoint': ('setpoint', 'send a total setpoint to a running graph; exit 0 once applied'),
    'launch': ('launch', "start the twin's node graph"),
    'demo': ('demo', 'the main job: the full graph on a step, recorded and analysed'),
    'record': ('record', 'record a running graph to MCAP'),
    'analyse': ('analyse', 'step figures of a recorded bag'),
    'simulate': ('simulate', 'offline closed-loop step response'),
    'taguchi': ('taguchi', 'Taguchi analysis of an L9 table'),
    'calibrate': ('calibrate', 'fit free parameters to reference data'),
    'doe': ('doe', 'the L9 study through the graph'),
    'fidelity': ('fidelity', 'the twin beside the paper: readings of Table I-II against Table IV'),
    'robust': ('robust', 'robust design: the L9 of the sizes under an outer array of noise'),
}


class UsageError(Exception):
    """A user mistake: printed as one line `pneu: error: ...`, exit status 2."""


def build_parser(selected: str | None = None) -> argparse.ArgumentParser:
    """The ``pneu`` parser; the subcommand ``selected`` gets its full arguments.

    :param selected: the command named on the command line (None: only the list).
    """
    parser = argparse.ArgumentParser(
        prog='pneu',
        description='pneu-twin: digital twin of a two-cylinder servo-pneumatic manipulator.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    for name, (module_name, summary) in COMMANDS.items():
        if name != selected:
            sub.add_parser(name, help=summary, add_help=False)
            continue
        module = import_module(f'pneu_twin.commands.{module_name}')
        command_parser = sub.add_parser(name, help=summary, description=module.__doc__)
        module.add_arguments(command_parser)
        command_parser.set_defaults(run=module.run)
    return parser


def numbers_as_values(argv: Sequence[str]) -> list[str]:
    """Keep negative numbers, ``-inf`` and ``-nan`` from being parsed as options.

    argparse takes ``-inf`` for an unknown flag; a leading space keeps every token
    that is a number a value (``float(' -inf')`` still parses), so the command's own
    check refuses it with the allowed range.
    """
    out = []
    for token in argv:
        try:
            float(token)
        except ValueError:
            out.append(token)
            continue
        out.append(' ' + token if token.startswith('-') else token)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    tokens = numbers_as_values(sys.argv[1:] if argv is None else argv)
    selected = next((t for t in tokens if not t.startswith('-')), None)
    parser = build_parser(selected if selected in COMMANDS else None)
    args = parser.parse_args(tokens)
    run: Callable[[argparse.Namespace], int] | None = getattr(args, 'run', None)
    if run is None:
        parser.print_help()
        return 2
    try:
        return run(args)
    except UsageError as error:
        print(f'pneu {args.command}: error: {error}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:   # output piped into `head` and the like
        sys.stderr.close()
        return 0


if __name__ == '__main__':
    # `python -m pneu_twin.cli` (so `pneu`) runs this file as __main__, a second copy:
    # commands raise pneu_twin.cli.UsageError, which only the importable module catches.
    from pneu_twin.cli import main as _importable_main
    sys.exit(_importable_main())
