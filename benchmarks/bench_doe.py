"""`pneu doe` benchmark: the nine L9 trials through ROS (5 s each), composed (the
default: each graph one process) with 1 and 2 jobs against one process per node
(`--processes`, the baseline) with 2 jobs, and the 81-run offline full-factorial check.
Aim (issue 12): the nine trials composed in under 20 s.

Each `pneu doe` runs in a fresh temporary folder (nothing to resume) with
--no-confirm --no-factorial, so the figure is the trials alone (graph runs, bag
analysis, the Taguchi analysis and the offline comparison of the nine).  The
machine's load is printed too: on 2 cores, 2 jobs x 5 node processes compete.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DURATION_S = 5.0


def _isolate() -> object | None:
    # The trials claim domains of their own; this process publishes nothing, but a
    # stray default domain must not be assumed free either.
    from pneu_twin.domain import claim_domain
    if 'ROS_DOMAIN_ID' in os.environ:
        return None
    lease = claim_domain()
    os.environ.update(lease.env())
    return lease


AIM_S = 20.0


def time_doe(jobs: int, processes: bool = False) -> tuple[float, int]:
    with tempfile.TemporaryDirectory(prefix='bench-doe-') as folder:
        start = time.monotonic()
        done = subprocess.run([sys.executable, '-m', 'pneu_twin.cli', 'doe', '--out', folder,
                               '--jobs', str(jobs), '--duration', str(DURATION_S),
                               '--no-confirm', '--no-factorial']
                              + (['--processes'] if processes else []),
                              capture_output=True, text=True, env=os.environ.copy())
        wall_s = time.monotonic() - start
        if done.returncode != 0:
            print(done.stderr[-2000:], file=sys.stderr)
        return wall_s, done.returncode


def time_factorial() -> float:
    from pneu_twin.model.params import load_params
    from pneu_twin.study.doe_checks import factorial_check
    from pneu_twin.model.closed_loop import StepScenario as Scenario

    base = load_params('paper')
    factorial_check(base, (3, 3, 1, 2), Scenario(0.1, 0.01))   # compile / warm up
    start = time.monotonic()
    check = factorial_check(base, (3, 3, 1, 2), Scenario(0.1, DURATION_S))
    wall_s = time.monotonic() - start
    print(f'offline full factorial: 81 runs x {DURATION_S:g} s, simulated and analysed in '
          f'{wall_s:.2f} s ({wall_s / 81 * 1e3:.0f} ms per run); true optimum '
          f'{"".join(map(str, check.true_optimum_levels))}')
    return wall_s


def main() -> None:
    _isolate()
    print(f'load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores', flush=True)
    time_factorial()
    walls = {}
    for jobs, processes in ((1, False), (2, False), (2, True)):
        wall_s, status = time_doe(jobs, processes)
        walls[jobs, processes] = wall_s
        mode = 'a process per node (--processes)' if processes else 'composed'
        aim = '' if processes else f' (aim < {AIM_S:g} s)'
        print(f'pneu doe, 9 trials x {DURATION_S:g} s through ROS, {mode}, --jobs {jobs}: '
              f'{wall_s:.1f} s wall{aim} ({wall_s / 9:.1f} s per trial)'
              f'{"" if status == 0 else f"; EXIT {status}"}; load average now '
              f'{os.getloadavg()[0]:.2f}', flush=True)
    best = min(walls[1, False], walls[2, False])
    print(f'composed vs processes (2 jobs each): {walls[2, True] / walls[2, False]:.2f}x the speed; '
          f'best composed {best:.1f} s (aim < {AIM_S:g} s); 2 jobs composed vs 1: '
          f'{walls[1, False] / walls[2, False]:.2f}x')


if __name__ == '__main__':
    main()
