"""`pneu doe` benchmark: the nine L9 trials through ROS (5 s each), in four ways, in
one run so that the ratios compare like with like on a shared machine:

- ``workers``: composed graphs in the long-lived warm worker (the default since issue
  12), with 1 and 2 jobs (its lanes); ``workers-2-no-overlap``: the same, each lane
  taking one trial at a time (``--no-overlap``: no start-up of the next graph while
  one steps);
- ``per-trial``: composed graphs, each in a fresh child process of its own (the path
  before issue 12: ``--process-per-trial``), 2 jobs: the baseline of the aim's ratio;
- ``processes``: one process per node (``--processes``), 2 jobs;

and the 81-run offline full-factorial check.  Aim (issue 12): the nine trials
composed in under 20 s.  Every mode's bags are compared with the first mode's,
state by state (positions, velocities, pressures of A and B at every sample).

Each `pneu doe` runs in a fresh temporary folder (nothing to resume) with
--no-confirm --no-factorial, so the figure is the trials alone (graph runs, bag
analysis, the Taguchi analysis and the offline comparison of the nine), from the
command's start to its exit, and the CPU time of the command and every process it
started (user + system, of the reaped descendants: ``RUSAGE_CHILDREN``).  The load
average is printed beside every figure: on 2 cores shared with other work the
absolute times are noisy; the ratios within one run are what counts, and the CPU
time, which the load moves less than the wall time.

``python benchmarks/bench_doe.py [--modes workers-2,per-trial-2,...]``; a mode named
more than once runs each time afresh (alternate modes to see the noise), and its best
time counts.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DURATION_S = 5.0
AIM_S = 20.0
# name: (jobs, extra pneu doe flags)
MODES = {'workers-1': (1, ()), 'workers-2': (2, ()),
         'workers-2-no-overlap': (2, ('--no-overlap',)),
         'per-trial-2': (2, ('--process-per-trial',)), 'processes-2': (2, ('--processes',))}
DEFAULT_MODES = ('workers-2', 'workers-1', 'per-trial-2', 'processes-2')
BASELINE = 'per-trial-2'


def _isolate() -> object | None:
    # The trials claim domains of their own; this process publishes nothing, but a
    # stray default domain must not be assumed free either.
    from pneu_twin.domain import claim_domain
    if 'ROS_DOMAIN_ID' in os.environ:
        return None
    lease = claim_domain()
    os.environ.update(lease.env())
    return lease


def _children_cpu_s() -> float:
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def time_doe(folder: Path, jobs: int, flags: tuple[str, ...]) -> tuple[float, float, int]:
    """Wall time [s], CPU time [s] (the command's and its descendants') and exit status
    of one ``pneu doe`` of the nine trials."""
    cpu_before = _children_cpu_s()
    start = time.monotonic()
    done = subprocess.run([sys.executable, '-m', 'pneu_twin.cli', 'doe', '--out', str(folder),
                           '--jobs', str(jobs), '--duration', str(DURATION_S),
                           '--no-confirm', '--no-factorial', *flags],
                          capture_output=True, text=True, env=os.environ.copy())
    wall_s = time.monotonic() - start
    cpu_s = _children_cpu_s() - cpu_before
    if done.returncode != 0:
        print(done.stderr[-2000:], file=sys.stderr)
    return wall_s, cpu_s, done.returncode


# the study's figures that must not depend on how the graphs ran (wall times may)
TRIAL_FIGURES = ('key', 'levels', 'ok', 'settling_time_s', 'response_s', 'settled',
                 'final_a_m', 'final_b_m', 'samples', 'params_sha256')


def same_study(first: Path, other: Path) -> bool:
    """``study.json`` of ``other`` has ``first``'s trial figures, offline comparison and
    Taguchi analysis."""
    import json

    a, b = (json.loads((folder / 'study.json').read_text()) for folder in (first, other))
    figures = lambda data: [{k: t[k] for k in TRIAL_FIGURES} for t in data['trials']]  # noqa: E731
    return (figures(a) == figures(b) and a['offline'] == b['offline']
            and a['analysis'] == b['analysis'])


def same_states(first: Path, other: Path) -> bool:
    """Every trial's bag in ``other`` holds ``first``'s states, sample for sample, and
    the study's figures are the same."""
    import numpy as np

    from pneu_twin.bag import read_run

    if not same_study(first, other):
        return False
    for n in range(1, 10):
        a, b = read_run(first / f'trial-{n}.mcap'), read_run(other / f'trial-{n}.mcap')
        for axis in ('a', 'b'):
            x, y = getattr(a, axis), getattr(b, axis)
            for name in ('t_s', 'position_m', 'velocity_m_s', 'pressure_cap_pa', 'pressure_rod_pa'):
                if not np.array_equal(getattr(x, name), getattr(y, name)):
                    return False
    return True


def time_factorial() -> float:
    from pneu_twin.model.closed_loop import StepScenario as Scenario
    from pneu_twin.model.params import load_params
    from pneu_twin.study.doe_checks import factorial_check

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
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--modes', default=','.join(DEFAULT_MODES),
                        help=f'comma-separated, of {", ".join(MODES)}')
    parser.add_argument('--no-factorial', action='store_true')
    args = parser.parse_args()
    modes = [m for m in args.modes.split(',') if m]
    unknown = [m for m in modes if m not in MODES]
    if unknown:
        parser.error(f'--modes: unknown {unknown}; known: {list(MODES)}')
    _isolate()
    print(f'load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores', flush=True)
    if not args.no_factorial:
        time_factorial()
    walls: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix='bench-doe-') as root:
        # a mode named twice (alternated with others, to see the noise) runs afresh
        folders = [Path(root) / f'{n}-{mode}' for n, mode in enumerate(modes)]
        for n, mode in enumerate(modes):
            jobs, flags = MODES[mode]
            load = os.getloadavg()[0]
            wall_s, cpu_s, status = time_doe(folders[n], jobs, flags)
            walls[mode] = min(wall_s, walls.get(mode, wall_s))
            aim = f' (aim < {AIM_S:g} s)' if mode.startswith('workers') else ''
            same = ('' if n == 0 or status != 0 else
                    f'; states and study figures {"identical to" if same_states(folders[0], folders[n]) else "DIFFER from"} {modes[0]}')
            print(f'pneu doe, 9 trials x {DURATION_S:g} s, {mode} (--jobs {jobs} '
                  f'{" ".join(flags)}): {wall_s:.1f} s wall{aim}, {wall_s / 9:.1f} s per trial, '
                  f'{cpu_s:.1f} s CPU'
                  f'{"" if status == 0 else f"; EXIT {status}"}{same}; load average '
                  f'{load:.1f} before, {os.getloadavg()[0]:.1f} after', flush=True)
    ok = [m for m in walls if m.startswith('workers')]
    if ok:
        best = min(ok, key=walls.__getitem__)
        print(f'best composed: {best} {walls[best]:.1f} s (aim < {AIM_S:g} s: '
              f'{"met" if walls[best] < AIM_S else "not met"})'
              + (f'; {walls[BASELINE] / walls[best]:.2f}x the speed of {BASELINE} '
                 '(a child process per trial, the path before issue 12)'
                 if BASELINE in walls else '')
              + (f'; {walls["processes-2"] / walls[best]:.2f}x the speed of processes-2'
                 if 'processes-2' in walls else ''))
    if 'workers-2-no-overlap' in walls and 'workers-2' in walls:
        print(f'workers, 2 jobs: the next graph starting up while one steps: '
              f'{walls["workers-2-no-overlap"] / walls["workers-2"]:.2f}x the speed of one '
              'graph at a time per lane (best of each mode)')
    if 'workers-1' in walls and 'workers-2' in walls:
        print(f'workers: 2 jobs {walls["workers-1"] / walls["workers-2"]:.2f}x the speed of 1')


if __name__ == '__main__':
    main()
