"""Benchmark of the plant core (issues 3 and 10): prints wall times and ratios, all in one run.

- one offline 5 s step response (0 -> 100 mm, paper preset) and its real-time factor,
  with the default substeps (0.1 ms moving, 0.25 ms at rest) and with uniform 25 us
  substeps (the substep of the regularised-friction stepper before issue 10);
- the 9-trial L9 batch and the 81-run full-factorial batch;
- baseline: the same model integrated by the event-driven ``solve_ivp`` reference
  (``model/event_reference.py``) one trial at a time, timed on a sample of the 81 runs
  and scaled to 81 (the full baseline takes many minutes).
"""
from __future__ import annotations

import time

from pneu_twin.model.closed_loop import StepScenario, simulate, simulate_batch
from pneu_twin.model.params import load_params
from pneu_twin.model.event_reference import simulate_events
from pneu_twin.model.sizes import factorial_param_sets, l9_param_sets

BASELINE_SAMPLE = 3


def timed(fn, repeat: int = 1) -> float:
    best = float('inf')
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    base = load_params('paper')
    scenario = StepScenario(setpoint_m=0.1, duration_s=5.0)
    simulate(base, StepScenario(0.1, 0.01))       # load the compiled kernel
    single = timed(lambda: simulate(base, scenario), repeat=5)
    simulate(base, StepScenario(0.1, 0.01), substep_s=2.5e-5, rest_substep_s=2.5e-5)
    uniform = timed(lambda: simulate(base, scenario, substep_s=2.5e-5, rest_substep_s=2.5e-5),
                    repeat=3)
    l9 = l9_param_sets(base)
    full = factorial_param_sets(base)
    t_l9 = timed(lambda: simulate_batch(l9, scenario))
    t_81 = timed(lambda: simulate_batch(full, scenario))
    sample = full[::len(full) // BASELINE_SAMPLE][:BASELINE_SAMPLE]
    simulate_events(base, StepScenario(0.1, 0.01))   # load its compiled flow functions
    t_sample = timed(lambda: [simulate_events(p, scenario) for p in sample])
    t_base_81 = t_sample / len(sample) * len(full)
    print(f'single 5 s step (paper, defaults):     {single * 1e3:8.1f} ms   '
          f'real-time factor {scenario.duration_s / single:6.1f}x   (aim >= 200x)')
    print(f'same, uniform 25 us substeps:          {uniform * 1e3:8.1f} ms   '
          f'real-time factor {scenario.duration_s / uniform:6.1f}x   '
          f'(defaults {uniform / single:4.1f}x faster)')
    print(f'L9 batch, 9 runs of 5 s:               {t_l9:8.3f} s    '
          f'{t_l9 / 9 * 1e3:6.1f} ms per run')
    print(f'full factorial batch, 81 runs of 5 s:  {t_81:8.3f} s    '
          f'{t_81 / 81 * 1e3:6.1f} ms per run')
    print(f'baseline event reference DOP853 1e-9: {t_sample / len(sample):8.3f} s per run '
          f'(sample of {len(sample)}), 81 runs ~ {t_base_81:7.1f} s')
    print(f'ratio factorial batch / baseline:      {t_81 / t_base_81:8.4f}   (aim < 0.1)')
    print(f'ratio single run / baseline run:       {single / (t_sample / len(sample)):8.4f}')


if __name__ == '__main__':
    main()
