"""Calibration benchmark: the 3-parameter fit to the paper's Table IV, old settings against new.

    python benchmarks/bench_calibration.py [--free NAME ...] [--starts N] [--json OUT]
                                           [--jobs N] [--pairs N] [--min-trial-step F]
                                           [--engines workers-2 ...]

The issue's aim: a 3-parameter calibration (``pneu calibrate``'s default free
parameters and budget: 8 starts, 2 refined, 15 evaluations, 9-point profiles) in
under a third of the time of the old settings, with the same answer.  All run in
this run, one after the other, on the same model:

- ``baseline``: the calibration as it was before issue 12: the old local stage (a new
  Jacobian at every accepted point, every one of the ``--refine`` best starts
  refined) in this process, serially, each run's settling time taken by the whole
  run analysis (``PNEU_SETTLING_PATH=analysis``, :mod:`pneu_twin.calibration.settling`);
- ``fast``: ``pneu calibrate``'s defaults: ``jacobian_reuse`` 0.5, ``refine_within``
  1.5, the batches split over ``--jobs`` forked processes, the settling time of X
  alone, the standard errors' Jacobian simulated in the profiles' batch, stopping
  profiles (each side ends at its first point above the threshold,
  :mod:`pneu_twin.calibration.profiles`), the answer's runs for the per-item figures
  started beside the profiles; the baseline's answer to the bit (parameters,
  standard errors, intervals, flags, residuals), its profiles' points a subset of
  the baseline's (the same numbers at the same values) plus the Jacobian's;
- ``stop`` (with ``--min-trial-step F`` > 0): ``fast`` whose local fits also end at a
  trial step under F of the finite-difference step (``pneu calibrate
  --min-trial-step F``, off by default): fewer runs, not the baseline's bits, an
  answer to hold against the tolerance below.

Printed: each fit's wall time, CPU time, simulations and load average, the
simulations, wall time and CPU time of each stage (starts, local fits, profiles,
summary; CPU of this process and of the pool's workers in their jobs, so CPU over
wall is the cores the stage kept busy; the summary's runs, made beside the profiles,
are charged to the summary's CPU when they are collected), the
ratio beside the aim (>= 3x; with ``--pairs N`` each pair's and their median, the
pairs in alternating order), and how close the answers are, against a tolerance taken from Table IV
itself: its settling times are printed to 0.1 s, so their rounding alone is an error
of RMS 0.1/sqrt(12) = 0.029 s; two fits whose RMS differ by less than a tenth of that
(0.0029 s), whose parameters differ by less than a tenth of their standard error, whose
standard errors differ by less than a tenth of their own uncertainty (a fraction
1/sqrt(2 (m - n)): 2.9 % for 9 trials and 3 parameters) and whose twins draw the same
Taguchi conclusions (ranking by Delta, optimal levels) are the same answer.  ``--engines`` adds the old engine comparison (the fast
settings on a local Dask cluster), and the Taguchi conclusions of the fitted twin
(ranking by Delta, optimal levels) are compared with Table IV's.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

from pneu_twin.calibration import (FitOptions, calibrate, resolve_free,
                                   table_reference_from_csv)
from pneu_twin.calibration.settling import analysis_path
from pneu_twin.cpus import available_cpus
from pneu_twin.commands.calibrate import DEFAULT_MIN_TRIAL_STEP
from pneu_twin.engine.executors import InProcessExecutor, dask_executor
from pneu_twin.model.closed_loop import StepScenario, simulate
from pneu_twin.model.params import load_params
from pneu_twin.study.table_csv import paper_table_iv_path
from pneu_twin.study.taguchi import analyse_taguchi

DEFAULT_FREE = ('friction.breakaway_n', 'friction.coulomb_n', 'control.gain_v_per_m')
AIM_RATIO = 3.0
TABLE_STEP_S = 0.1                                  # Table IV prints settling times to 0.1 s
ROUNDING_RMS_S = TABLE_STEP_S / math.sqrt(12.0)     # RMS of a uniform rounding error
RMS_TOLERANCE_S = 0.1 * ROUNDING_RMS_S
STD_FRACTION = 0.1


def conclusions(levels, settling_times_s) -> dict:
    """Ranking by Delta (S/N and mean tables) and optimal levels of a Taguchi analysis."""
    analysis = analyse_taguchi(levels, settling_times_s)
    return {'settling_times_s': [round(float(t), 3) for t in settling_times_s],
            'sn_delta_db': [round(d, 3) for d in analysis.sn_table.delta],
            'sn_rank': list(analysis.sn_table.rank),
            'mean_rank': list(analysis.mean_table.rank),
            'optimal_levels': list(analysis.optimal_levels)}


def timed_fit(name, reference, base, free, options, executor, jobs):
    load = os.getloadavg()[0]
    cpu_before = _cpu_s()
    began = time.perf_counter()
    try:
        result = calibrate(reference, base, free, options, executor, jobs=jobs)
    finally:
        executor.close()
    wall = time.perf_counter() - began
    cpu = _cpu_s() - cpu_before
    print(f'{name}: {result.simulations} simulations in {wall:.1f} s wall, {cpu:.1f} s CPU '
          f'(this process and its pool; {jobs} job(s)); load average {load:.1f} '
          f'before, {os.getloadavg()[0]:.1f} after; RMS {result.rms:.6f} s', flush=True)
    for stage in result.stages:
        busy = stage.cpu_time_s / stage.wall_time_s if stage.wall_time_s > 0 else 0.0
        print(f'  {stage.name:9s} {stage.simulations:4d} simulations {stage.wall_time_s:6.2f} s '
              f'wall {stage.cpu_time_s:6.2f} s CPU ({busy:.2f} cores busy)')
    return result, wall, cpu


def _cpu_s() -> float:
    """CPU seconds of this process and of its ended children (the pool's processes)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def compare(old, new, levels) -> tuple[bool, str]:
    """Same answer within the Table IV tolerance (module docs)? And the figures.

    :param levels: the table's size levels (for the twin's Taguchi conclusions).
    """
    d_rms = abs(new.rms - old.rms)
    lines, same = [f'RMS {old.rms:.6f} -> {new.rms:.6f} s (|diff| {d_rms:.2e} s, '
                   f'tolerance {RMS_TOLERANCE_S:.4f} s)'], d_rms <= RMS_TOLERANCE_S
    # a standard error from m residuals and n parameters is itself uncertain by a
    # fraction 1/sqrt(2 (m - n)) (29 % for Table IV's 9 trials and 3 parameters)
    se_fraction = STD_FRACTION / math.sqrt(2.0 * max(old.residual_count - len(old.parameters), 1))
    for p, q in zip(old.parameters, new.parameters):
        allowed = STD_FRACTION * (p.std_error if p.std_error is not None else p.high - p.low)
        same &= abs(q.value - p.value) <= allowed
        se_line = ''
        if p.std_error is not None and q.std_error is not None:
            d_se = abs(q.std_error / p.std_error - 1.0)
            same &= d_se <= se_fraction
            se_line = (f'; standard error {p.std_error:.4g} -> {q.std_error:.4g} '
                       f'({100 * d_se:.2f} %, tolerance {100 * se_fraction:.1f} %)')
        else:
            same &= p.std_error == q.std_error
        lines.append(f'{p.name}: {p.value:.6g} -> {q.value:.6g} {p.unit} '
                     f'(|diff| {abs(q.value - p.value):.2e}, tolerance {allowed:.3g}){se_line}')
    old_t = [i.figures.get('simulated_settling_time_s') for i in old.items]
    new_t = [i.figures.get('simulated_settling_time_s') for i in new.items]
    if None not in old_t and None not in new_t and levels:
        a, b = conclusions(levels, old_t), conclusions(levels, new_t)
        agree = a['sn_rank'] == b['sn_rank'] and a['optimal_levels'] == b['optimal_levels']
        same &= agree
        lines.append(f'twin\'s Taguchi conclusions: rank {a["sn_rank"]} -> {b["sn_rank"]}, '
                     f'optimum {a["optimal_levels"]} -> {b["optimal_levels"]}: '
                     f'{"the same" if agree else "DIFFERENT"}')
    same &= _profiles_line(old, new, lines)
    residuals_same = [i.residuals for i in old.items] == [i.residuals for i in new.items]
    old_d, new_d = old.to_dict(), new.to_dict()
    bitwise = [k for k in old_d if k not in ('wall_time_s', 'starts', 'simulations')
               and old_d[k] == new_d[k]]
    lines.append(f'per-trial residuals {"identical" if residuals_same else "differ"}; '
                 f'identical fields: {", ".join(bitwise)}')
    return same, '\n  '.join(lines)


def _profiles_line(old, new, lines: list[str]) -> bool:
    """Stopping profiles take some of the full grid's points (and the Jacobian's): the
    ones both took must be the same numbers, the intervals and flags the same."""
    common = differ = 0
    for p, q in zip(old.profiles, new.profiles):
        full = dict(zip(p.values, p.rms))
        for value, rms in zip(q.values, q.rms):
            if value in full:
                common += 1
                differ += full[value] != rms
    flags = [(p.profile_interval, p.determined, p.reason) for p in old.parameters] == \
        [(q.profile_interval, q.determined, q.reason) for q in new.parameters]
    lines.append(f'profiles: {sum(len(q.values) for q in new.profiles)} points taken '
                 f'(baseline {sum(len(p.values) for p in old.profiles)}), {common} of them at '
                 f'the baseline\'s values, {differ} of those differ; intervals and '
                 f'determined flags {"identical" if flags else "DIFFERENT"}')
    return flags and differ == 0


def report(name: str, baseline, result, ratio: float, cpu_ratio: float, levels) -> bool:
    """Print ``result`` against the baseline: ratios beside the aim, the answers' gap."""
    same, figures = compare(baseline, result, levels)
    print(f'{name}: speed-up {ratio:.2f}x in wall time (aim >= {AIM_RATIO:g}x: '
          f'{"met" if ratio >= AIM_RATIO else "NOT met"}); {cpu_ratio:.2f}x less CPU, '
          f'{baseline.simulations / result.simulations:.2f}x fewer simulations; '
          f'same answer within the Table IV tolerance: {"yes" if same else "NO"}\n  {figures}',
          flush=True)
    return same


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--free', nargs='+', default=list(DEFAULT_FREE))
    parser.add_argument('--starts', type=int, default=8)
    parser.add_argument('--refine', type=int, default=2)
    parser.add_argument('--max-nfev', type=int, default=15)
    parser.add_argument('--params', default='paper')
    parser.add_argument('--jobs', type=int, default=available_cpus())
    parser.add_argument('--json', type=Path, default=None)
    parser.add_argument('--out', type=Path, default=None, help='write the fitted preset YAML')
    parser.add_argument('--pairs', type=int, default=1,
                        help='baseline/fast pairs, in alternating order (default 1)')
    parser.add_argument('--min-trial-step', type=float, default=0.0,
                        help='also run fast with this min_trial_step (> 0; default: no)')
    parser.add_argument('--engines', nargs='*', default=[],
                        help='also run the fast settings on these engines (workers-N)')
    args = parser.parse_args(argv)

    base = load_params(args.params)
    reference = table_reference_from_csv(paper_table_iv_path())
    free = resolve_free(args.free, base)
    levels = [item.levels for item in reference.items]
    budget = dict(starts=args.starts, refine=args.refine, max_nfev=args.max_nfev)
    fast_options = FitOptions(**budget, jacobian_reuse=0.5, refine_within=1.5,
                              min_trial_step=DEFAULT_MIN_TRIAL_STEP, profile_stop=True)

    def run_baseline():
        with analysis_path():   # the old residual path, for the baseline only
            return timed_fit('baseline', reference, base, free, FitOptions(**budget),
                             InProcessExecutor(), 1)

    def run_fast():
        return timed_fit('fast', reference, base, free, fast_options, InProcessExecutor(),
                         args.jobs)

    # The compiled loop loaded before either fit, so the first fit does not pay for it.
    simulate(base, StepScenario(setpoint_m=0.0, duration_s=1e-3))
    baseline, wall_old, cpu_old = run_baseline()
    result, wall, cpu = run_fast()
    ratio = wall_old / wall
    same = report('fast', baseline, result, ratio, cpu_old / cpu, levels)
    # More pairs in alternating order (fast first, then baseline first, ...), so that a
    # load that changes during the run does not favour whichever fit comes second.
    ratios, cpu_ratios = [ratio], [cpu_old / cpu]
    for pair in range(1, args.pairs):
        first, second = (run_fast, run_baseline) if pair % 2 else (run_baseline, run_fast)
        runs = {}
        for run in (first, second):
            runs[run] = run()
        (old_fit, w_old, c_old), (new_fit, w_new, c_new) = runs[run_baseline], runs[run_fast]
        assert old_fit.to_dict() | {'wall_time_s': 0} == baseline.to_dict() | {'wall_time_s': 0}
        assert new_fit.to_dict() | {'wall_time_s': 0} == result.to_dict() | {'wall_time_s': 0}
        ratios.append(w_old / w_new)
        cpu_ratios.append(c_old / c_new)
    if args.pairs > 1:
        median = statistics.median(ratios)
        print(f'fast over {args.pairs} pairs (alternating order; the same fits each time): '
              f'wall speed-up {", ".join(f"{r:.2f}" for r in ratios)}x, median {median:.2f}x '
              f'(aim >= {AIM_RATIO:g}x: {"met" if median >= AIM_RATIO else "NOT met"}); CPU '
              f'{", ".join(f"{r:.2f}" for r in cpu_ratios)}x less', flush=True)
    if args.min_trial_step > 0.0:
        stop, wall_stop, cpu_stop = timed_fit(
            'stop', reference, base, free, replace(fast_options,
                                                   min_trial_step=args.min_trial_step),
            InProcessExecutor(), args.jobs)
        report('stop', baseline, stop, wall_old / wall_stop, cpu_old / cpu_stop, levels)
    for name in args.engines:
        if not (name.startswith('workers-') and name[8:].isdigit()):
            raise SystemExit(f'--engines {name!r}: use workers-N')
        other, other_wall, _ = timed_fit(name, reference, base, free, fast_options,
                                      dask_executor(workers=int(name[8:])), 1)
        identical = {k: v for k, v in other.to_dict().items() if k != 'wall_time_s'} == \
            {k: v for k, v in result.to_dict().items() if k != 'wall_time_s'}
        print(f'{name}: {wall / other_wall:.2f}x the speed of fast in-process; fit '
              f'{"identical" if identical else "DIFFERENT"}')

    paper = conclusions(levels, [item.observation.settling_times_s[0]
                                 for item in reference.items])
    simulated = [i.figures.get('simulated_settling_time_s') for i in result.items]
    twin = conclusions(levels, simulated) if all(t is not None for t in simulated) else None
    print(f'free: {", ".join(args.free)}; {len(reference.items)} trials')
    for p in result.parameters:
        print(f'  {p.describe()}')
    for item in result.items:
        twin_s = item.figures['simulated_settling_time_s']
        twin_text = 'not settled' if twin_s is None else f'{twin_s:.3f} s'
        print(f'  {item.label}: observed {item.figures["observed_settling_time_s"]:.2f} s, '
              f'twin {twin_text}, residual {item.residuals[0]:+.3f}')
    print(f'paper  : rank(S/N delta) {paper["sn_rank"]}, optimum {paper["optimal_levels"]}')
    if twin is None:
        print('twin   : some trials do not settle: no Taguchi analysis')
    else:
        same_conclusions = twin['sn_rank'] == paper['sn_rank'] and \
            twin['optimal_levels'] == paper['optimal_levels']
        print(f'twin   : rank(S/N delta) {twin["sn_rank"]}, optimum {twin["optimal_levels"]}; '
              f'conclusions reproduced: {"yes" if same_conclusions else "no"}')
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({'fit': result.to_dict(), 'baseline': baseline.to_dict(),
                                         'wall_time_s': wall, 'baseline_wall_time_s': wall_old,
                                         'ratio': ratio, 'cpu_ratio': cpu_old / cpu,
                                         'pair_ratios': ratios, 'pair_cpu_ratios': cpu_ratios,
                                         'stages': {name: [st.__dict__ for st in fit.stages]
                                                    for name, fit in (('baseline', baseline),
                                                                      ('fast', result))},
                                         'same_answer': same,
                                         'paper': paper, 'twin': twin}, indent=2))
    if args.out:
        from pneu_twin.calibration import write_preset
        write_preset(args.out, result)
    return 0


if __name__ == '__main__':
    sys.exit(main())
