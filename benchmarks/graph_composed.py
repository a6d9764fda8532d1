"""The composed part of bench_graph.py: the lock-step graph in one process against its floor.

``pneu launch --composed --sim-time`` (plant, two controllers, splitter: one process, one
executor) on the 0 -> 100 mm step, run several times, each just after
``graph_floor.py`` (the four raw callbacks and publications of a step with no twin work:
what the twin cannot go below on this machine at this moment); medians, since the
load of the shared cores swings within seconds.  Beside them the twin's own work per
step without DDS (``graph_twin_work.py``), and one run each with the recorder and on
the SingleThreadedExecutor.  Steps/s and CPU per step come from the plant's summary
line (counted from the first step: start-up left out).
"""
from __future__ import annotations

import os
import re
import subprocess
import sys

COMPOSED_AIM = 5.0     # x real time at 1 ms, lock-step, composed (issue 12)
COMPOSED_REPEATS = 3   # composed runs, each after a floor run (medians reported)


def run_composed(duration_s: float, executor: str, record: bool = False) -> str:
    """A composed lock-step scenario (``pneu launch --composed``); the plant's summary line."""
    import tempfile
    with tempfile.TemporaryDirectory(prefix='bench-composed-') as folder:
        args = [sys.executable, '-m', 'pneu_twin.cli', 'launch', '--composed', '--sim-time',
                '--setpoint', '0.1', '--duration', str(duration_s), '--executor', executor]
        if record:
            args += ['--record', os.path.join(folder, 'bench.mcap')]
        done = subprocess.run(args, capture_output=True, text=True, env=os.environ.copy(),
                              timeout=600)
    if done.returncode != 0:
        raise RuntimeError(f'composed run failed ({done.returncode}):\n{done.stdout[-3000:]}')
    return next(line for line in done.stdout.splitlines() if '[plant] lockstep summary' in line)


def steps_per_s(line: str) -> float:
    return float(re.search(r'([\d.]+) steps/s', line).group(1))


def cpu_per_step(line: str) -> float:
    """CPU us per step of a plant summary (the process's: every node's, when composed)."""
    return float(re.search(r'([\d.]+) us cpu/step', line).group(1))


def _child(script: str, pattern: str) -> re.Match:
    """Run a benchmark script of this folder in a child process; its figures' match."""
    out = subprocess.run([sys.executable, os.path.join(os.path.dirname(__file__), script)],
                         capture_output=True, text=True, env=os.environ.copy(), timeout=600).stdout
    return re.search(pattern, out)


def composed_floor() -> tuple[float, float]:
    """(steps/s, CPU us/step) of graph_floor.py, in a child process."""
    found = _child('graph_floor.py', r'floor ([\d.]+) steps/s, ([\d.]+) us cpu/step')
    return float(found.group(1)), float(found.group(2))


def composed_figures(duration_s: float, rate: float, raw: float) -> None:
    """Composed lock-step (events executor, no recorder) COMPOSED_REPEATS times, each
    ``duration_s`` [s] of the step scenario, against ``rate`` (the processes' mean steps/s)
    and ``raw`` (the raw round trips' mean /s) measured just before; each
    after a floor run (the load swings within seconds: medians, and each run beside its
    floor); the twin's own work without DDS; then the recorder and the other executor."""
    from statistics import median
    work = _child('graph_twin_work.py', r'twin work ([\d.]+) us/step, model ([\d.]+) us/step')
    print(f'twin work per composed step without DDS (graph_twin_work.py): {work.group(1)} us '
          f'CPU, of which the model {work.group(2)} us; load {os.getloadavg()[0]:.2f}', flush=True)
    runs = []
    for _ in range(COMPOSED_REPEATS):
        floor, floor_cpu = composed_floor()
        line = run_composed(duration_s, 'events')
        runs.append((steps_per_s(line), cpu_per_step(line), floor, floor_cpu))
        print(f'lock-step composed (events executor): {runs[-1][0]:.0f} steps/s = '
              f'{runs[-1][0] / 1000:.2f} x real time, {runs[-1][1]:.0f} us cpu/step; floor '
              f'just before {floor:.0f} steps/s, {floor_cpu:.0f} us cpu/step; load '
              f'{os.getloadavg()[0]:.2f}', flush=True)
    composed, cpu, floor, floor_cpu = (median(r[i] for r in runs) for i in range(4))
    print(f'lock-step composed, median of {COMPOSED_REPEATS}: {composed:.0f} steps/s = '
          f'{composed / 1000:.2f} x real time at 1 ms (aim >= {COMPOSED_AIM:g}x), '
          f'{composed / rate:.2f}x the processes (mean), {composed / raw:.2f} of the raw round '
          f'trip (mean); {cpu:.0f} us cpu/step = {cpu / floor_cpu:.2f}x the floor\'s '
          f'({floor_cpu:.0f} us, {floor:.0f} steps/s); at the floor\'s rate the aim is '
          f'{"within" if floor >= COMPOSED_AIM * 1000 else "beyond"} this load\'s reach',
          flush=True)
    for executor, record in (('events', True), ('single', False)):
        line = run_composed(duration_s, executor, record)
        print(f'lock-step composed ({executor} executor{", with the recorder" if record else ""}): '
              f'{steps_per_s(line):.0f} steps/s = {steps_per_s(line) / 1000:.2f} x real time, '
              f'{cpu_per_step(line):.0f} us cpu/step (every node\'s); load '
              f'{os.getloadavg()[0]:.2f}', flush=True)
