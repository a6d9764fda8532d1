"""The full `pneu fidelity` study (opt-in, minutes) in-process and on a local Dask cluster.

    python benchmarks/bench_fidelity.py [--engines in-process workers-2 ...]
                                        [--reading NAME ...] [--json OUT] [--report MD] [--plot PNG]

Baseline, measured in the same run: one L9 batch (nine 5 s closed-loop steps of the
paper preset through `simulate_batch`, the study's unit of work) and the machine's
load average.  Then the whole study (every reading fitted and evaluated, the regime
maps) as `pneu fidelity` runs it, once per engine (``in-process``: no Dask;
``workers-N``: a local cluster of N processes, its start-up included), each from
scratch (no resume folder): wall time, simulated steps, the ratio to the L9 baseline
and to the first engine, and whether the results are identical to the first engine's
(wall times aside).  The target is under 10 minutes on 2 cores.  ``--reading``
runs only those readings (no regime maps): a short check of the benchmark itself.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from pneu_twin.engine.executors import InProcessExecutor, dask_executor
from pneu_twin.model.closed_loop import simulate_batch
from pneu_twin.model.params import load_params
from pneu_twin.study.sizes import l9_param_sets
from pneu_twin.study.fidelity_readings import select_readings
from pneu_twin.study.fidelity_report import markdown_report, plot_study, study_dict, to_json
from pneu_twin.study.fidelity_runner import FitBudget
from pneu_twin.study.fidelity_study import run_study


def executor_of(name: str):
    """``in-process`` or ``workers-N``."""
    if name == 'in-process':
        return InProcessExecutor()
    if name.startswith('workers-') and name[8:].isdigit() and int(name[8:]) >= 1:
        return dask_executor(workers=int(name[8:]))
    raise SystemExit(f'--engines {name!r}: use in-process or workers-N (N >= 1)')


def without_times(value):
    if isinstance(value, dict):
        return {k: without_times(v) for k, v in value.items() if k not in ('wall_s', 'wall_time_s')}
    if isinstance(value, list):
        return [without_times(v) for v in value]
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--engines', nargs='+', default=['in-process', 'workers-2'])
    parser.add_argument('--reading', nargs='+', default=None)
    parser.add_argument('--json', type=Path, default=None)
    parser.add_argument('--report', type=Path, default=None)
    parser.add_argument('--plot', type=Path, default=None)
    args = parser.parse_args(argv)

    sets = l9_param_sets(load_params('paper'))
    simulate_batch(sets[:1])                       # load the compiled model
    began = time.perf_counter()
    simulate_batch(sets)
    l9_s = time.perf_counter() - began
    print(f'baseline: one L9 batch (9 x 5 s steps) {l9_s:.2f} s '
          f'({5.0 * 9 / l9_s:.0f}x real time); load average {os.getloadavg()[0]:.1f} on '
          f'{os.cpu_count()} cores', flush=True)

    budget = FitBudget()
    readings = select_readings(args.reading)
    with_maps = args.reading is None
    first = None
    for name in args.engines:
        load = os.getloadavg()[0]
        began = time.perf_counter()
        executor = executor_of(name)
        try:
            study = run_study(readings, budget, with_maps=with_maps, executor=executor,
                              on_progress=lambda p, item: print(
                                  f'  {name}: {p.done}/{p.total} jobs', file=sys.stderr,
                                  flush=True))
        finally:
            executor.close()
        wall = time.perf_counter() - began
        fits = sum(r.fit['simulations'] for r in study.readings if r.fit)
        evaluated = sum(1 for r in study.readings if r.settling_times_s is not None)
        steps = fits + 9 * evaluated + 9 * sum(len(m.capacity_factors) * len(m.viscous_n_s_m)
                                               for m in study.maps or ())
        document = study_dict(study.readings, study.maps, study.wall_s,
                              {'fit_starts': budget.starts, 'fit_max_nfev': budget.max_nfev})
        document['engine'] = study.engine
        data = without_times(json.loads(to_json(document)))
        data.pop('engine')
        if first is None:
            first = (name, wall, data, study)
            versus = ''
        else:
            same = 'identical' if data == first[2] else 'DIFFERENT'
            versus = (f'; {first[1] / wall:.2f}x the speed of {first[0]} '
                      f'({wall / first[1]:.2f}x its time); results {same}')
        print(f'{name}: {len(study.readings)} readings ({evaluated} evaluated)'
              f'{", 2 regime maps" if with_maps else ""}, {steps} simulated 5 s steps in '
              f'{wall:.0f} s, cluster start included ({steps / wall:.1f} steps/s, '
              f'{wall / l9_s:.0f} L9 baselines; {"within" if wall < 600 else "OVER"} the '
              f'10 min target); load average {load:.1f} before, {os.getloadavg()[0]:.1f} '
              f'after{versus}', flush=True)
    name, wall, data, study = first
    document = study_dict(study.readings, study.maps, study.wall_s, {})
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
