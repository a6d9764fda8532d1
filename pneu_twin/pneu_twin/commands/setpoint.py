"""Send one total setpoint to a running graph on /pneu/setpoint, validated first; exit 0 once the splitter applied it.

The value is checked against the chosen preset (finite, >= 0, within the reach
min(stroke_a / ratio_a, stroke_b / (1 - ratio_a))) before anything is sent.  The
setpoint is published latched (reliable, transient_local, depth 1) and stamped with
the wall time; the splitter answers a setpoint it applies by publishing both
cylinder setpoints with that stamp.  Exit status 0 exactly when that answer has
arrived; 1, with one line, when no splitter is on this ROS_DOMAIN_ID or it did not
answer within ``--timeout`` (it refused the value, see its log); 2 for bad input.
Negative numbers are values, not options: ``pneu setpoint -0.1`` is refused as
out of range, not parsed as a flag.
"""
from __future__ import annotations

import argparse
import math
import sys

from pneu_twin.commands.usage import UsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('metres', type=str, help='total setpoint X = x_a + x_b [m], e.g. 0.1')
    parser.add_argument('--preset', default='paper',
                        help="parameter set whose strokes and split bound the setpoint "
                             "(name or YAML path; default 'paper')")
    parser.add_argument('--timeout', type=float, default=5.0,
                        help='seconds to wait for the splitter to apply it (default 5)')


def check_setpoint(metres: str, preset: str) -> float:
    """The setpoint as float, or :class:`UsageError` naming the allowed range."""
    from pneu_twin.model.params import ParameterError, load_params
    try:
        value = float(metres)
    except ValueError:
        raise UsageError(f'setpoint {metres!r} is not a number of metres') from None
    try:
        params = load_params(preset)
    except ParameterError as error:
        raise UsageError(str(error)) from None
    splitter = params.splitter()
    try:
        splitter.check(value)
    except ValueError as error:
        raise UsageError(f'{error} m (preset {preset!r})') from None
    return value


def run(args: argparse.Namespace) -> int:
    value = check_setpoint(args.metres, args.preset)
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        raise UsageError(f'--timeout {args.timeout!r} must be a positive number of seconds')
    from pneu_twin.setpoint_client import LatchedSetpoint, domain_id
    publisher = LatchedSetpoint(value)
    try:
        delivery = publisher.wait_applied(args.timeout)
    finally:
        publisher.close()
    if not delivery.applied:
        if delivery.splitters == 0:
            print(f'pneu setpoint: no splitter on ROS_DOMAIN_ID {domain_id()} answered within '
                  f'{args.timeout:g} s; {value:g} m was not applied', file=sys.stderr)
        else:
            print(f'pneu setpoint: the splitter on ROS_DOMAIN_ID {domain_id()} did not apply '
                  f'{value:g} m within {args.timeout:g} s (refused? see its log)', file=sys.stderr)
        return 1
    if delivery.splitters > 1:
        print(f'pneu setpoint: warning: {delivery.splitters} splitters on ROS_DOMAIN_ID '
              f'{domain_id()}; another graph shares this domain', file=sys.stderr)
    if not delivery.readers_acknowledged:
        print('pneu setpoint: warning: a reader of /pneu/setpoint (a recorder?) had not '
              'acknowledged it when the command left; it may be missing from a bag',
              file=sys.stderr)
    print(f'pneu setpoint: {value:g} m applied by the splitter ({delivery.waited_s:.2f} s)')
    return 0
