"""Calibration study (opt-in, minutes): fit the twin to the paper's Table IV.

    python benchmarks/bench_calibration.py [--free NAME ...] [--starts N] [--json OUT]
                                           [--engines in-process workers-2 ...]

Reports the best RMS error, the fitted values with their uncertainty, the wall time
of the fit (the issue's benchmark: a 3-parameter fit to the 9-trial table) on each
engine (``in-process``: no Dask, the baseline; ``workers-N``: a local Dask cluster of
N processes, its start-up included) with the ratio to the first engine and whether
the fit is identical to its fit (wall time aside), and
whether the calibrated twin reproduces the paper's conclusions: the Taguchi analysis
(:func:`pneu_twin.study.analyse_taguchi`) of the calibrated twin's nine settling
times, its factor ranking by Delta and its optimal levels, against the same analysis
of Table IV (ranking P1 first; optimum P1=3, P2=3, P3=1, P4=2).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from pneu_twin.calibration import (FitOptions, calibrate, resolve_free,
                                   table_reference_from_csv)
from pneu_twin.engine.executors import InProcessExecutor, dask_executor
from pneu_twin.model.params import load_params
from pneu_twin.study.table_csv import paper_table_iv_path
from pneu_twin.study.taguchi import analyse_taguchi

DEFAULT_FREE = ('friction.breakaway_n', 'friction.coulomb_n', 'control.gain_v_per_m')


def conclusions(levels, settling_times_s) -> dict:
    """Ranking by Delta (S/N and mean tables) and optimal levels of a Taguchi analysis."""
    analysis = analyse_taguchi(levels, settling_times_s)
    return {'settling_times_s': [round(float(t), 3) for t in settling_times_s],
            'sn_delta_db': [round(d, 3) for d in analysis.sn_table.delta],
            'sn_rank': list(analysis.sn_table.rank),
            'mean_rank': list(analysis.mean_table.rank),
            'optimal_levels': list(analysis.optimal_levels)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--free', nargs='+', default=list(DEFAULT_FREE))
    parser.add_argument('--starts', type=int, default=16)
    parser.add_argument('--refine', type=int, default=2)
    parser.add_argument('--max-nfev', type=int, default=15)
    parser.add_argument('--params', default='paper')
    parser.add_argument('--json', type=Path, default=None)
    parser.add_argument('--out', type=Path, default=None, help='write the fitted preset YAML')
    parser.add_argument('--engines', nargs='+', default=['in-process', 'workers-2'])
    args = parser.parse_args(argv)

    base = load_params(args.params)
    reference = table_reference_from_csv(paper_table_iv_path())
    free = resolve_free(args.free, base)
    options = FitOptions(starts=args.starts, refine=args.refine, max_nfev=args.max_nfev)
    first = None
    for name in args.engines:
        load = os.getloadavg()[0]
        began = time.perf_counter()
        if name == 'in-process':
            executor = InProcessExecutor()
        elif name.startswith('workers-') and name[8:].isdigit():
            executor = dask_executor(workers=int(name[8:]))
        else:
            raise SystemExit(f'--engines {name!r}: use in-process or workers-N')
        try:
            result = calibrate(reference, base, free, options, executor)
        finally:
            executor.close()
        wall = time.perf_counter() - began
        data = result.to_dict()
        data.pop('wall_time_s', None)
        versus = ''
        if first is None:
            first = (name, wall, data, result)
        else:
            versus = (f'; {first[1] / wall:.2f}x the speed of {first[0]}; fit '
                      f'{"identical" if data == first[2] else "DIFFERENT"}')
        print(f'{name}: {result.simulations} simulations in {wall:.1f} s, cluster start '
              f'included ({result.simulations / wall:.1f} runs/s); load average {load:.1f} '
              f'before, {os.getloadavg()[0]:.1f} after{versus}', flush=True)
    name, wall, _, result = first

    levels = [item.levels for item in reference.items]
    paper = conclusions(levels, [item.observation.settling_times_s[0]
                                 for item in reference.items])
    simulated = [i.figures.get('simulated_settling_time_s') for i in result.items]
    twin = None
    if all(t is not None for t in simulated):
        twin = conclusions(levels, simulated)
    print(f'free: {", ".join(args.free)}; {len(reference.items)} trials; '
          f'{result.simulations} simulations; wall time {wall:.1f} s')
    print(f'RMS error: start {result.start_rms:.3f} s -> fit {result.rms:.3f} s')
    for p in result.parameters:
        print(f'  {p.describe()}')
    for item in result.items:
        print(f'  {item.label}: observed {item.figures["observed_settling_time_s"]:.2f} s, '
              f'twin {item.figures["simulated_settling_time_s"]}, residual {item.residuals[0]:+.3f}')
    print(f'paper  : rank(S/N delta) {paper["sn_rank"]}, optimum {paper["optimal_levels"]}')
    if twin is None:
        print('twin   : some trials do not settle: no Taguchi analysis')
    else:
        print(f'twin   : rank(S/N delta) {twin["sn_rank"]}, optimum {twin["optimal_levels"]}, '
              f'delta {twin["sn_delta_db"]} dB')
        same = twin['sn_rank'] == paper['sn_rank'] and \
            twin['optimal_levels'] == paper['optimal_levels']
        print(f'conclusions reproduced: {"yes" if same else "no"} '
              f'(ranking {"same" if twin["sn_rank"] == paper["sn_rank"] else "differs"}, '
              f'optimum {"same" if twin["optimal_levels"] == paper["optimal_levels"] else "differs"})')
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({'fit': result.to_dict(), 'wall_time_s': wall,
                                         'paper': paper, 'twin': twin}, indent=2))
    if args.out:
        from pneu_twin.calibration import write_preset
        write_preset(args.out, result)
    return 0


if __name__ == '__main__':
    sys.exit(main())
