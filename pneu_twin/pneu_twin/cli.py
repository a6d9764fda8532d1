"""The `pneu` command: the front door for users without `ros2`.

A thin face over the cores, readers and launchers: it parses arguments, calls
them, and prints.  Each subcommand lives in its own module under
``pneu_twin.commands`` (``add_arguments(parser)`` and ``run(args) -> int``), listed in
:data:`COMMANDS` and imported by :func:`command_module` only when it is the one given.
"""
from __future__ import annotations

import argparse
import gc
import os
import sys
from collections.abc import Callable, Sequence
from types import ModuleType

from pneu_twin.commands.usage import UsageError
from pneu_twin.dds import transport_env

# name -> one-line help, in the order of `pneu --help`
COMMANDS: dict[str, str] = {
    'setpoint': 'send a total setpoint to a running graph; exit 0 once applied',
    'launch': "start the twin's node graph",
    'demo': 'the main job: the full graph on a step, recorded and analysed',
    'record': 'record a running graph to MCAP',
    'analyse': 'step figures of a recorded bag',
    'simulate': 'offline closed-loop step response',
    'taguchi': 'Taguchi analysis of an L9 table',
    'calibrate': 'fit free parameters to reference data',
    'doe': 'the L9 study through the graph',
    'fidelity': 'the twin beside the paper: readings of Table I-II against Table IV',
    'robust': 'robust design: the L9 of the sizes under an outer array of noise',
}


def command_module(name: str) -> ModuleType:
    """The module of subcommand ``name``, imported now.

    Explicit imports, one per command, and only of the command given: `pneu setpoint`
    must not pay for numba, scipy and matplotlib (seconds of CPU on a loaded machine)
    that other commands need.

    :raises KeyError: ``name`` is not a subcommand.
    """
    match name:
        case 'setpoint':
            from pneu_twin.commands import setpoint as module
        case 'launch':
            from pneu_twin.commands import launch as module
        case 'demo':
            from pneu_twin.commands import demo as module
        case 'record':
            from pneu_twin.commands import record as module
        case 'analyse':
            from pneu_twin.commands import analyse as module
        case 'simulate':
            from pneu_twin.commands import simulate as module
        case 'taguchi':
            from pneu_twin.commands import taguchi as module
        case 'calibrate':
            from pneu_twin.commands import calibrate as module
        case 'doe':
            from pneu_twin.commands import doe as module
        case 'fidelity':
            from pneu_twin.commands import fidelity as module
        case 'robust':
            from pneu_twin.commands import robust as module
        case _:
            raise KeyError(name)
    return module


def build_parser(selected: str | None = None) -> argparse.ArgumentParser:
    """The ``pneu`` parser; the subcommand ``selected`` gets its full arguments.

    :param selected: the command named on the command line (None: only the list).
    """
    parser = argparse.ArgumentParser(
        prog='pneu',
        description='pneu-twin: digital twin of a two-cylinder servo-pneumatic manipulator.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    for name, summary in COMMANDS.items():
        if name != selected:
            sub.add_parser(name, help=summary, add_help=False)
            continue
        module = command_module(name)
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
        transport_env(os.environ)   # a bad PNEU_DDS_TRANSPORT is refused before anything runs
    except ValueError as error:
        print(f'pneu {args.command}: error: {error}', file=sys.stderr)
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


def exit_after(status: int) -> None:
    """Exit with ``status``, sparing the interpreter's teardown its collections.

    What is garbage now is collected (its finalizers run); what is alive is frozen, so
    the teardown's collections do not walk every object of statsmodels, scipy, numba
    and matplotlib again (0.56-0.73 s of each command's end, measured; 0.08-0.09 s
    frozen).  Nothing else is skipped: exit handlers run and the streams are flushed as
    in any exit, and Python never promised ``__del__`` for objects alive at exit.
    """
    gc.collect()
    gc.freeze()
    sys.exit(status)


if __name__ == '__main__':
    exit_after(main())
