"""``make bench``: every benchmark in this folder (each a ``bench_*.py`` script printing
its figures), one after the other, then the aims in one table.

Each script runs in a process of its own: a script that ends with ``sys.exit`` (most
do, with their status) or leaves rclpy or a Dask cluster behind cannot stop or skew
the ones after it.  Their output is passed through as it comes, and every line that
names an aim (``aim >=``, ``aim <``, ...) is kept for the table at the end, under the
script's name, so the note's figures can be read off one place.  Exit status: 0 when
every script exited 0, else 1 (the failed ones are named).

``python benchmarks/run_all.py [NAME ...]``: only the scripts whose names contain a
NAME (``graph``, ``doe``), all by default.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).parent
AIM_LINE = re.compile(r'\baims?\b', re.IGNORECASE)


def scripts(names: list[str]) -> list[Path]:
    """The benchmark scripts to run, in name order.

    :param names: parts of names to keep (empty: all).
    """
    found = sorted(HERE.glob('bench_*.py'))
    return [s for s in found if not names or any(n in s.name for n in names)]


def run(script: Path) -> tuple[int, list[str]]:
    """Run one script, its output passed through; its status and its aim lines."""
    aims: list[str] = []
    with subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, bufsize=1,
                          env=dict(os.environ, PYTHONUNBUFFERED='1')) as child:
        assert child.stdout is not None
        for line in child.stdout:
            print(line, end='', flush=True)
            if AIM_LINE.search(line):
                aims.append(line.rstrip())
    return child.returncode, aims


def main(argv: list[str]) -> int:
    chosen = scripts(argv)
    if not chosen:
        print('no benchmarks match: ' + ' '.join(argv) if argv else 'no benchmarks yet')
        return 1
    table: list[tuple[str, int, list[str]]] = []
    for script in chosen:
        print(f'== {script.name}', flush=True)
        status, aims = run(script)
        table.append((script.name, status, aims))
    print('\n== the aims, as printed above (ratios within each script\'s own run)')
    for name, status, aims in table:
        said = '' if status == 0 else f'  (exited {status})'
        print(f'{name}{said}')
        for line in aims or ['  (prints no aim)']:
            print(f'  {line.strip()}')
    failed = [name for name, status, _ in table if status != 0]
    if failed:
        print(f'failed: {", ".join(failed)}')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
