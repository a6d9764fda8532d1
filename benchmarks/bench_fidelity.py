"""The full `pneu fidelity` study (opt-in, minutes): its wall time against one L9 batch.

    python benchmarks/bench_fidelity.py [--jobs N] [--json OUT] [--report MD] [--plot PNG]

Baseline, measured in the same run: one L9 batch (nine 5 s closed-loop steps of the
paper preset through `simulate_batch`, the study's unit of work) and the machine's
load average.  Then the whole study (every reading fitted and evaluated, the regime
maps) as `pneu fidelity` runs it, with the count of simulated steps, the wall time,
and the ratio to the L9 baseline; the target is under 10 minutes on 2 cores.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from pneu_twin.model.closed_loop import simulate_batch
from pneu_twin.model.params import load_params
from pneu_twin.model.sizes import l9_param_sets
from pneu_twin.study.fidelity_readings import select_readings
from pneu_twin.study.fidelity_report import markdown_report, plot_study, study_dict, to_json
from pneu_twin.study.fidelity_runner import FitBudget
from pneu_twin.study.fidelity_study import run_study


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--json', type=Path, default=None)
    parser.add_argument('--report', type=Path, default=None)
    parser.add_argument('--plot', type=Path, default=None)
    args = parser.parse_args(argv)

    sets = l9_param_sets(load_params('paper'))
    simulate_batch(sets[:1])                       # load the compiled model
    began = time.perf_counter()
    simulate_batch(sets)
    l9_s = time.perf_counter() - began
    load_before = os.getloadavg()[0]
    print(f'baseline: one L9 batch (9 x 5 s steps) {l9_s:.2f} s '
          f'({5.0 * 9 / l9_s:.0f}x real time); load average {load_before:.1f} on '
          f'{os.cpu_count()} cores', flush=True)

    budget = FitBudget()
    study = run_study(select_readings(None), budget, with_maps=True, jobs=args.jobs,
                      progress=lambda line: print(f'  {line}', file=sys.stderr, flush=True))
    fits = sum(r.fit['simulations'] for r in study.readings if r.fit)
    evaluated = sum(1 for r in study.readings if r.settling_times_s is not None)
    steps = fits + 9 * evaluated + 9 * sum(len(m.capacity_factors) * len(m.viscous_n_s_m)
                                           for m in study.maps)
    print(f'full study: {len(study.readings)} readings ({evaluated} evaluated), 2 regime maps, '
          f'{steps} simulated 5 s steps in {study.wall_s:.0f} s with {args.jobs} jobs '
          f'({study.wall_s / l9_s:.0f} L9 baselines; {"within" if study.wall_s < 600 else "OVER"}'
          f' the 10 min target); load average after {os.getloadavg()[0]:.1f}')
    document = study_dict(study.readings, study.maps, study.wall_s,
                          {'jobs': args.jobs, 'fit_starts': budget.starts,
                           'fit_max_nfev': budget.max_nfev})
    if args.json:
        args.json.write_text(to_json(document))
    if args.report:
        args.report.write_text(markdown_report(document, study.readings, study.maps))
    if args.plot:
        plot_study(str(args.plot), study.readings, study.maps)
    best = min((r for r in study.readings if r.rmse_s is not None), key=lambda r: r.rmse_s)
    print(f'closest to Table IV: {best.name}, RMSE {best.rmse_s:.3f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
