"""Benchmark `pneu analyse` (our MCAP reader + step analysis) against two general readers.

Writes a synthetic 1 kHz recording of both cylinders (``/pneu/a/state``,
``/pneu/b/state``, plus the setpoints: a step every 10 s) with the twin's bag writer,
for 1 minute (~120 k messages) and 10 minutes (~1.2 M), then, each in a process of its
own so that its peak memory (``ru_maxrss``) is its own:

- ``pneu``: :func:`analyse_bag` (what ``pneu analyse`` does: streamed step by step),
- ``pneu-whole``: :func:`read_run` + :func:`analyse_run` (the whole bag in memory, as
  ``pneu analyse --plot`` reads it),
- ``rosbags``: ``rosbags.rosbag2.Reader`` + ``deserialize_cdr`` of every message,
- ``mcap_ros2``: ``mcap`` reader + ``mcap_ros2`` decoder factory, every message.

Each is run ``--repeat`` times; the best time and the largest peak memory are printed.
The machine may be shared: compare the rows of one run, not runs on different days.

    python benchmarks/bench_analyse.py [--repeat 2] [--minutes 1 10] [--keep DIR]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TOOLS = ('pneu', 'pneu-whole', 'rosbags', 'mcap_ros2')
# The aims of issue 12 (item 4), printed beside the figures.
AIM_SPEED_VS_ROSBAGS = 3.0        # pneu analyse decode rate / rosbags', same bag
AIM_MEMORY_GROWTH = 1.25          # peak on the longest bag / peak on the shortest


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0   # kB on Linux


def _file_messages(path: str) -> int:
    from mcap.reader import make_reader
    with open(path, 'rb') as stream:
        return make_reader(stream).get_summary().statistics.message_count


def child(tool: str, path: str) -> None:
    """Decode one bag with one tool; print seconds, messages and peak memory as JSON."""
    if tool == 'pneu':
        from pneu_twin.analysis.bag_analysis import analyse_bag
    elif tool == 'pneu-whole':
        from pneu_twin.analysis import analyse_run
        from pneu_twin.bag import read_run
    elif tool == 'rosbags':
        from rosbags.rosbag2 import Reader
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    else:
        from mcap.reader import make_reader
        from mcap_ros2.decoder import DecoderFactory
    imported_mb = _peak_rss_mb()
    start = time.perf_counter()
    if tool == 'pneu':
        analysis = analyse_bag(path)
        assert analysis.steps
        count = _file_messages(path)     # every message of the file is decoded
    elif tool == 'pneu-whole':
        analysis = analyse_run(read_run(path))
        assert analysis.steps
        count = _file_messages(path)     # every message of the file is decoded
    elif tool == 'rosbags':
        store = get_typestore(Stores.EMPTY)
        count = 0
        with Reader(path) as reader:
            for connection in reader.connections:
                store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
            for connection, _, raw in reader.messages():
                store.deserialize_cdr(raw, connection.msgtype)
                count += 1
    else:
        count = 0
        with open(path, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _ in reader.iter_decoded_messages(log_time_order=False):
                count += 1
    seconds = time.perf_counter() - start
    print(json.dumps({'seconds': seconds, 'messages': count, 'peak_mb': _peak_rss_mb(),
                      'imported_mb': imported_mb}))


def measure(tool: str, path: Path, repeat: int) -> dict[str, float]:
    runs = []
    for _ in range(repeat):
        done = subprocess.run([sys.executable, __file__, '--child', tool, str(path)],
                              env=os.environ.copy(), capture_output=True, text=True, check=True)
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    best = min(runs, key=lambda r: r['seconds'])
    return {'seconds': best['seconds'], 'messages': best['messages'],
            'peak_mb': max(r['peak_mb'] for r in runs),
            'imported_mb': min(r['imported_mb'] for r in runs)}


def write_bag(path: Path, minutes: float) -> float:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # a test helper since issue 13
    from tests.helpers.synthetic import write_synthetic_run
    duration_s = 60.0 * minutes
    levels = (0.02, 0.12, 0.05, 0.10)
    steps = tuple((1.0 + 10.0 * k, levels[k % len(levels)]) for k in range(int(duration_s // 10)))
    start = time.perf_counter()
    write_synthetic_run(path, duration_s=duration_s, steps=steps, tau_s=0.15)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=2)
    parser.add_argument('--minutes', type=float, nargs='+', default=[1.0, 10.0])
    parser.add_argument('--keep', type=Path, help='write the bags here and keep them')
    parser.add_argument('--child', nargs=2, metavar=('TOOL', 'BAG'), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(*args.child)
        return
    folder = args.keep or Path(tempfile.mkdtemp(prefix='pneu-bench-'))
    folder.mkdir(parents=True, exist_ok=True)
    try:
        rows = []
        for minutes in args.minutes:
            bag = folder / f'synthetic_{minutes:g}min.mcap'
            if not bag.exists():
                seconds = write_bag(bag, minutes)
                print(f'wrote {bag.name}: {bag.stat().st_size / 1e6:.1f} MB in {seconds:.1f} s',
                      flush=True)
            for tool in TOOLS:
                result = measure(tool, bag, args.repeat)
                rows.append((minutes, tool, result))
                rate = result['messages'] / result['seconds']
                print(f'  {minutes:g} min  {tool:<10} {result["messages"]:>9} messages  '
                      f'{result["seconds"]:7.2f} s  {rate:>9,.0f} msg/s  '
                      f'peak {result["peak_mb"]:6.1f} MB '
                      f'({result["imported_mb"]:.1f} MB after imports)', flush=True)
        print('\nsummary (best of %d, same machine, same run):' % args.repeat)
        for minutes in args.minutes:
            by_tool = {tool: r for m, tool, r in rows if m == minutes}
            ours = by_tool['pneu']
            speed = ours['messages'] / ours['seconds']
            others = ', '.join(
                f'{speed / (r["messages"] / r["seconds"]):.2f}x {tool}'
                for tool, r in by_tool.items() if tool != 'pneu')
            print(f'  {minutes:g} min: pneu analyse {speed:,.0f} msg/s = {others}; '
                  f'peak memory {ours["peak_mb"]:.0f} MB '
                  f'(+{ours["peak_mb"] - ours["imported_mb"]:.0f} MB over its imports)')
        longest, shortest = max(args.minutes), min(args.minutes)
        peak = {(m, tool): r['peak_mb'] for m, tool, r in rows}
        rate = {(m, tool): r['messages'] / r['seconds'] for m, tool, r in rows}
        speed_ratio = rate[(longest, 'pneu')] / rate[(longest, 'rosbags')]
        print(f'\naims (issue 12, item 4), {longest:g}-minute bag:')
        print(f'  decode rate vs rosbags: {speed_ratio:.2f}x   aim >= {AIM_SPEED_VS_ROSBAGS:g}x   '
              f'{"met" if speed_ratio >= AIM_SPEED_VS_ROSBAGS else "NOT met"}')
        if longest != shortest:
            for tool in ('pneu', 'pneu-whole'):
                growth = peak[(longest, tool)] / peak[(shortest, tool)]
                aim = (f'aim <= {AIM_MEMORY_GROWTH:g}x   '
                       f'{"met" if growth <= AIM_MEMORY_GROWTH else "NOT met"}'
                       if tool == 'pneu' else '(reference: the whole bag in memory)')
                print(f'  peak memory {longest:g} min / {shortest:g} min, {tool}: '
                      f'{peak[(longest, tool)]:.0f} / {peak[(shortest, tool)]:.0f} MB = '
                      f'{growth:.2f}x   {aim}')
    finally:
        if args.keep is None:
            shutil.rmtree(folder, ignore_errors=True)


if __name__ == '__main__':
    main()
