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

# name -> module under pneu_twin.commands; each module defines
# `add_arguments(parser)` and `run(args) -> int`.
COMMANDS: dict[str, str] = {
    'setpoint': 'setpoint',
    'launch': 'launch',
    'demo': 'demo',
    'record': 'record',
    'analyse': 'analyse',
    'simulate': 'simulate',
    'taguchi': 'taguchi',
    'calibrate': 'calibrate',
    'doe': 'doe',
    'fidelity': 'fidelity',
}


class UsageError(Exception):
    """A user mistake: printed as one line `pneu: error: ...`, exit status 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='pneu',
        description='pneu-twin: digital twin of a two-cylinder servo-pneumatic manipulator.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    for name, module_name in COMMANDS.items():
        module = import_module(f'pneu_twin.commands.{module_name}')
        doc = (module.__doc__ or '').strip().splitlines()[0] if module.__doc__ else ''
        command_parser = sub.add_parser(name, help=doc, description=module.__doc__)
        module.add_arguments(command_parser)
        command_parser.set_defaults(run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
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
