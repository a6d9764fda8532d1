"""Benchmark of the plant core (issues 3, 10 and 12): wall times and ratios, all in one run.

- one offline 5 s step response (0 -> 100 mm, paper preset) and its real-time factor,
  with the default substeps and with uniform 25 us substeps (the substep of the
  regularised-friction stepper before issue 10);
- the 9-trial L9 batch and the 81-run full-factorial batch;
- two baselines of the same closed loop, one trial at a time, timed on a sample of the
  81 runs and scaled to 81 (each full baseline takes many minutes):
  the event-driven ``solve_ivp`` reference (``model/event_reference.py``, DOP853), and
  an LSODA integration of the same equations with the sign of the velocity in the
  friction smoothed (``tanh(v / 1 mm/s)``, the former regularised model: LSODA cannot
  take a set-valued friction), kept here only as the baseline issue 3 measured against.

Apart from the run times, the compile time: a fresh interpreter imports the model and
runs one short step with an empty numba cache (cold: everything compiled) and with the
cache just written (warm: what every later start pays); numba keeps the machine code
on disk (``model/jit_cache.py``), so the cold figure is paid once per source change.

Each figure is printed beside its aim.  Measure on an idle machine: the load average
is printed at the start and the end.
"""
from __future__ import annotations

import math
import os
import resource
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np
from scipy.integrate import solve_ivp

from pneu_control.logic import p_law_voltage
from pneu_twin.model import kernel as k
from pneu_twin.model.closed_loop import StepScenario, _splitter, simulate, simulate_batch
from pneu_twin.model.event_reference import simulate_events
from pneu_twin.model.packing import initial_state, pack
from pneu_twin.model.params import PlantParams, load_params
from pneu_twin.study.sizes import factorial_param_sets, l9_param_sets
from pneu_twin.model.stick_slip import friction_level

BASELINE_SAMPLE = 3
REGULARISATION_M_S = 1e-3   # the former preset's regularisation velocity
AIM_REAL_TIME = 200.0       # issue 10 / 12: single 5 s step >= 200x real time
AIM_FACTORIAL_RATIO = 1.0 / 20.0   # issue 12: 81 runs < 1/20 of the LSODA baseline


@numba.njit
def _regularised_rates(y, p, u, out):
    """dy/dt of both axes (paper dynamics) with friction f v + L(v) tanh(v / v_reg) [SI]."""
    m11, _, m22 = k.mass_matrix(p)
    for base, offset, mass, voltage in ((k.AXIS_A, 0, m11, u[0]),
                                        (k.AXIS_B, k.STATE_AXIS, m22, u[1])):
        x, v = y[offset + k.X], y[offset + k.V]
        p1, p2 = y[offset + k.P1], y[offset + k.P2]
        xr = k.spool_target(voltage, p[base + k.DEAD_ZONE])
        m1, m2 = k.chamber_flows(xr, p1, p2, p, base)
        dp1, dp2 = k.pressure_rates(x, v, p1, p2, m1, m2, p, base)
        force = k.pneumatic_force(p1, p2, p, base) - p[base + k.F_VISC] * v \
            - friction_level(v, p1, p2, p, base) * math.tanh(v / REGULARISATION_M_S)
        accel = force / mass
        stroke = p[base + k.STROKE]
        if (x <= 0.0 and v <= 0.0 and accel < 0.0) or (x >= stroke and v >= 0.0 and accel > 0.0):
            accel = 0.0   # one-sided end stops hold a resting piston
        out[offset + k.X] = v
        out[offset + k.V] = accel
        out[offset + k.P1] = dp1
        out[offset + k.P2] = dp2
        out[offset + k.XR] = 0.0


def simulate_lsoda(params: PlantParams, scenario: StepScenario, period_s: float = 1e-3,
                   rtol: float = 1e-8) -> np.ndarray:
    """The closed loop (zero-order hold per period) integrated by LSODA; the states [SI]."""
    splitter = _splitter(params)
    after = np.array(splitter.split(scenario.setpoint_m))
    gain = params.control.gain_v_per_m
    vec = pack(params)
    scale = np.array([params.cylinder_a.stroke_m, 1.0, 6e5, 6e5, 1.0,
                      params.cylinder_b.stroke_m, 1.0, 6e5, 6e5, 1.0])
    y = initial_state(params)
    u = np.empty(2)
    out = np.empty(k.N_STATE)
    n_steps = int(round(scenario.duration_s / period_s))
    states = np.empty((n_steps + 1, k.N_STATE))

    def rhs(_t, state):
        _regularised_rates(state, vec, u, out)
        return out.copy()

    for step in range(n_steps + 1):
        states[step] = y
        u[0] = p_law_voltage(gain, after[0], y[k.X])
        u[1] = p_law_voltage(gain, after[1], y[k.STATE_AXIS + k.X])
        if step < n_steps:
            t0 = step * period_s
            sol = solve_ivp(rhs, (t0, t0 + period_s), y, method='LSODA', rtol=rtol,
                            atol=scale * rtol)
            y = sol.y[:, -1].copy()
            for offset, stroke in ((0, params.cylinder_a.stroke_m),
                                   (k.STATE_AXIS, params.cylinder_b.stroke_m)):
                y[offset + k.X] = min(max(y[offset + k.X], 0.0), stroke)
    return states


def timed(fn, repeat: int = 1) -> float:
    """Best wall time [s] of ``repeat`` calls."""
    return timed_both(fn, repeat)[0]


def timed_both(fn, repeat: int = 1) -> tuple[float, float]:
    """Best wall time and best CPU time of this process [s] of ``repeat`` calls.

    On a shared machine the wall time includes the time other work holds the cores; the
    CPU time is what the run itself costs, near the wall time of an idle machine.
    """
    best_wall = best_cpu = float('inf')
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        best_wall = min(best_wall, time.perf_counter() - start)
        best_cpu = min(best_cpu, time.process_time() - start_cpu)
    return best_wall, best_cpu


_FIRST_STEP = ('from pneu_twin.model.closed_loop import StepScenario, simulate; '
               'from pneu_twin.model.params import load_params; '
               "simulate(load_params('paper'), StepScenario(0.1, 0.01))")


def start_up(cache_dir: str) -> tuple[float, float]:
    """Wall and CPU time [s] of a fresh interpreter importing the model and running one
    10 ms step, with numba's cache in ``cache_dir`` (empty: the cold compile)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([sys.executable, '-c', _FIRST_STEP], env=env, check=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)


def verdict(ok: bool) -> str:
    return 'met' if ok else 'NOT met'


def main() -> None:
    load_start = os.getloadavg()
    base = load_params('paper')
    scenario = StepScenario(setpoint_m=0.1, duration_s=5.0)
    simulate(base, StepScenario(0.1, 0.01))       # load the compiled kernel
    single, single_cpu = timed_both(lambda: simulate(base, scenario), repeat=7)
    simulate(base, StepScenario(0.1, 0.01), substep_s=2.5e-5, rest_substep_s=2.5e-5)
    uniform = timed(lambda: simulate(base, scenario, substep_s=2.5e-5, rest_substep_s=2.5e-5),
                    repeat=3)
    l9 = l9_param_sets(base)
    full = factorial_param_sets(base)
    t_l9 = timed(lambda: simulate_batch(l9, scenario), repeat=3)
    t_81, t_81_cpu = timed_both(lambda: simulate_batch(full, scenario), repeat=2)
    sample = full[::len(full) // BASELINE_SAMPLE][:BASELINE_SAMPLE]
    simulate_events(base, StepScenario(0.1, 0.01))   # load its compiled flow functions
    t_events = timed(lambda: [simulate_events(p, scenario) for p in sample]) / len(sample)
    simulate_lsoda(base, StepScenario(0.1, 0.01))    # compile the regularised rates
    t_lsoda = timed(lambda: [simulate_lsoda(p, scenario) for p in sample]) / len(sample)
    with tempfile.TemporaryDirectory(prefix='pneu-numba-') as cache_dir:
        cold, cold_cpu = start_up(cache_dir)
        warm, warm_cpu = start_up(cache_dir)
    load_end = os.getloadavg()
    factor = scenario.duration_s / single
    factor_cpu = scenario.duration_s / single_cpu
    ratio_lsoda = t_81 / (t_lsoda * len(full))
    ratio_events = t_81 / (t_events * len(full))
    print(f'load average (1 min) at start {load_start[0]:.2f}, at end {load_end[0]:.2f} '
          f'({os.cpu_count()} cores)')
    print(f'single 5 s step (paper, defaults):      {single * 1e3:8.1f} ms   '
          f'real-time factor {factor:6.1f}x   aim >= {AIM_REAL_TIME:.0f}x: '
          f'{verdict(factor >= AIM_REAL_TIME)}')
    print(f'  the same on CPU time (idle estimate): {single_cpu * 1e3:8.1f} ms   '
          f'real-time factor {factor_cpu:6.1f}x   aim >= {AIM_REAL_TIME:.0f}x: '
          f'{verdict(factor_cpu >= AIM_REAL_TIME)}')
    print(f'same, uniform 25 us substeps:           {uniform * 1e3:8.1f} ms   '
          f'real-time factor {scenario.duration_s / uniform:6.1f}x   '
          f'(defaults {uniform / single:4.1f}x faster)')
    print(f'L9 batch, 9 runs of 5 s:                {t_l9:8.3f} s    '
          f'{t_l9 / 9 * 1e3:6.1f} ms per run')
    print(f'full factorial batch, 81 runs of 5 s:   {t_81:8.3f} s    '
          f'{t_81 / 81 * 1e3:6.1f} ms per run   (CPU {t_81_cpu:.3f} s)')
    print(f'baseline LSODA rtol 1e-8 (regularised): {t_lsoda:8.3f} s per run '
          f'(sample of {len(sample)}), 81 runs ~ {t_lsoda * len(full):7.1f} s')
    print(f'baseline event reference DOP853 1e-9:   {t_events:8.3f} s per run '
          f'(sample of {len(sample)}), 81 runs ~ {t_events * len(full):7.1f} s')
    print(f'ratio factorial / LSODA baseline:       {ratio_lsoda:8.4f}   aim < '
          f'{AIM_FACTORIAL_RATIO:.3f}: {verdict(ratio_lsoda < AIM_FACTORIAL_RATIO)}')
    print(f'ratio factorial / event reference:      {ratio_events:8.4f}   aim < '
          f'{AIM_FACTORIAL_RATIO:.3f}: {verdict(ratio_events < AIM_FACTORIAL_RATIO)}')
    print(f'ratio single run / event reference run: {single / t_events:8.4f}')
    print(f'start-up, import + first step, cold numba cache (compile): {cold:6.1f} s wall, '
          f'{cold_cpu:6.1f} s CPU; cached: {warm:5.1f} s wall, {warm_cpu:5.1f} s CPU')


if __name__ == '__main__':
    main()
