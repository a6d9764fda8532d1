"""Record the twin's topics to one MCAP file, as `ros2 bag record -s mcap` would.

Subscribes to every twin topic (or those given), writes until Ctrl-C (or SIGTERM),
then prints how many messages it wrote and lost per topic.  The file is complete after
Ctrl-C; after a kill it is readable up to its last flush (every 0.5 s).  The folder is
checked before anything starts (exists, writable, 16 MB free); a disk that fills up
during the recording stops it with one line and exit status 1, the file readable up
to its last complete chunk.
"""
from __future__ import annotations

import argparse
import sys

from pneu_control.contract import TOPICS_BY_NAME
from pneu_twin.commands.usage import UsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('-o', '--output', required=True, metavar='BAG',
                        help='the .mcap file to create')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='record only these twin topics (default: all: '
                             + ', '.join(TOPICS_BY_NAME) + ')')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='stamp log times with /clock (sim-time runs)')
    parser.add_argument('--compression', choices=('zstd', 'lz4', 'none'), default='zstd',
                        help='chunk compression (default zstd)')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace BAG if it exists')


def run(args: argparse.Namespace) -> int:
    from pathlib import Path
    output = Path(args.output)
    topics = list(dict.fromkeys(args.topics)) if args.topics else list(TOPICS_BY_NAME)
    unknown = [t for t in topics if t not in TOPICS_BY_NAME]
    if unknown:
        raise UsageError(f'--topics: {", ".join(unknown)} not twin topics '
                         f'(known: {", ".join(TOPICS_BY_NAME)})')
    from pneu_twin.bag.writer import (MIN_FREE_BYTES_FOR_A_BAG, OutputPathError,
                                      check_writable)
    try:
        check_writable(output, option='-o', overwrite=args.overwrite,
                       min_free_bytes=MIN_FREE_BYTES_FOR_A_BAG)
    except OutputPathError as error:
        hint = ' (give --overwrite to replace it)' if output.exists() else ''
        raise UsageError(f'{error}{hint}') from None

    # ROS is imported here, not at the top: `pneu analyse` and `pneu --help` need none.
    from rclpy.parameter import Parameter

    from pneu_twin.recorder_node import RecordingFailed, record
    try:
        path, counts, report = record([
        Parameter('output', value=str(output)),
        Parameter('topics', value=topics),
        Parameter('compression', value=args.compression),
        Parameter('overwrite', value=bool(args.overwrite)),
        Parameter('use_sim_time', value=bool(args.use_sim_time)),
        ], args=[])
    except RecordingFailed as error:
        print(f'pneu record: error: {error}', file=sys.stderr, flush=True)
        return 1
    print(f'wrote {path}\n{report}', flush=True)
    return 0
