"""Step figures against analytic answers and against python-control's ``step_info``.

Figures are taken at samples (as python-control does), so an analytic instant t* is
found as the first sample at or after it: the tolerances below are one sample period
``DT`` (plus float round-off), derived from that, not fitted to outputs.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pneu_twin.analysis import (RunAnalysis, StepFigures, analyse_run, format_table,
                                step_figures)
from pneu_twin.run import AxisSeries, Run, SetpointEvents

DT = 1e-3          # sample period [s]
EPS = 1e-9         # float round-off on times [s]
FIGURE_KEYS = {'settling_time_s', 'rise_time_s', 'overshoot_pct', 'peak_m', 'final_m',
               'steady_state_error_m'}


def first_order(t, t_step, y0, y1, tau):
    """y0 before the step, then y1 + (y0 - y1) exp(-(t - t_step)/tau)."""
    return np.where(t < t_step, y0, y1 + (y0 - y1) * np.exp(-(t - t_step) / tau))


def second_order(t, zeta, wn):
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), zeta < 1."""
    wd = wn * math.sqrt(1 - zeta ** 2)
    return 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t)
                                         + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t))


def samples(duration, t0=0.0):
    return t0 + np.arange(int(round(duration / DT)) + 1) * DT


# --- first order ----------------------------------------------------------------------

@pytest.mark.parametrize('y0,y1', [(0.0, 0.1), (0.03, 0.13), (0.12, 0.02), (0.0, -0.05)],
                         ids=['from zero', 'from non-zero', 'negative step', 'to negative'])
def test_first_order_settles_at_minus_tau_ln_band(y0, y1):
    tau, t_step, band = 0.25, 0.5037, 0.02      # a step between two samples
    t = samples(8.0)
    y = first_order(t, t_step, y0, y1, tau)
    figures = step_figures(t, y, t_step_s=t_step, y_init_m=y0, setpoint_m=y1, band=band)

    # In band when |y - y_final| < band |y_final - y0|; with y_final = y[-1] (MATLAB's
    # default) the crossing is at exp(-s/tau) = band + (1 - band) exp(-T/tau).
    decay_end = math.exp(-(t[-1] - t_step) / tau)
    crossing = -tau * math.log(band + (1 - band) * decay_end)
    assert crossing == pytest.approx(-tau * math.log(band), abs=1e-9)
    assert figures.settled
    # The settling instant is the first sample after the crossing.
    assert crossing - EPS <= figures.settling_time_s <= crossing + DT + EPS
    # Rise 10 % -> 90 %: tau ln 9, each end quantised to the next sample.
    assert figures.rise_time_s == pytest.approx(tau * math.log(9), abs=DT + EPS)
    assert figures.overshoot_pct == 0.0
    assert figures.final_m == pytest.approx(y1, abs=abs(y1 - y0) * decay_end + 1e-15)
    assert figures.peak_m == figures.final_m      # monotone: the peak is the last sample
    assert figures.steady_state_error_m == pytest.approx(figures.final_m - y1, abs=0)


@pytest.mark.parametrize('band', [0.01, 0.05, 0.1])
def test_band_is_a_fraction_of_the_step_size(band):
    tau = 0.1
    t = samples(3.0)
    y = first_order(t, 0.0, 0.2, 0.1, tau)
    figures = step_figures(t, y, t_step_s=0.0, y_init_m=0.2, band=band)
    crossing = -tau * math.log(band)
    assert crossing - 1e-6 <= figures.settling_time_s <= crossing + DT + EPS


def test_times_are_measured_from_the_step_and_earlier_samples_ignored():
    tau = 0.2
    t = samples(6.0)
    late = step_figures(t, first_order(t, 2.0, 0.0, 0.1, tau), t_step_s=2.0, y_init_m=0.0)
    early = step_figures(t, first_order(t, 0.0, 0.0, 0.1, tau), t_step_s=0.0, y_init_m=0.0)
    assert late.settling_time_s == pytest.approx(early.settling_time_s, abs=EPS)
    assert late.rise_time_s == pytest.approx(early.rise_time_s, abs=EPS)


# --- second order, underdamped --------------------------------------------------------

def test_underdamped_second_order_peak_overshoot_rise_settling():
    zeta, wn = 0.3, 10.0
    t = samples(10.0)
    y = second_order(t, zeta, wn)
    figures = step_figures(t, y, t_step_s=0.0, y_init_m=0.0, setpoint_m=1.0)
    assert figures.settled

    sigma = zeta / math.sqrt(1 - zeta ** 2)
    overshoot = 100 * math.exp(-math.pi * sigma)               # 37.23 %
    # Sampling the peak misses it by at most y''(tp) (DT/2)^2 / 2 <= wn^2 DT^2 / 8.
    peak_error = wn ** 2 * DT ** 2 / 8
    assert figures.overshoot_pct == pytest.approx(overshoot, abs=100 * peak_error + 1e-9)
    assert figures.peak_m == pytest.approx(1 + math.exp(-math.pi * sigma), abs=peak_error)
    assert figures.final_m == pytest.approx(1.0, abs=1e-12)    # exp(-zeta wn 10) ~ 1e-13

    def y_of(s):
        return float(second_order(np.array([s]), zeta, wn)[0])
    # Rise: first crossings of 0.1 and 0.9 on the way up (before the first peak).
    t_peak = math.pi / (wn * math.sqrt(1 - zeta ** 2))
    t10 = brentq(lambda s: y_of(s) - 0.1, 0.0, t_peak)
    t90 = brentq(lambda s: y_of(s) - 0.9, 0.0, t_peak)
    assert figures.rise_time_s == pytest.approx(t90 - t10, abs=DT + EPS)

    # Settling: the last time |y - 1| reaches 2 %, found on a fine grid then refined.
    fine = np.arange(0.0, 3.0, 1e-5)
    outside = np.flatnonzero(np.abs(second_order(fine, zeta, wn) - 1.0) >= 0.02)
    last = fine[outside[-1]]
    crossing = brentq(lambda s: abs(y_of(s) - 1.0) - 0.02, last, last + 1e-5)
    assert crossing - EPS <= figures.settling_time_s <= crossing + DT + EPS
    # ... and inside the textbook envelope bound -ln(0.02 sqrt(1 - zeta^2)) / (zeta wn).
    assert figures.settling_time_s <= -math.log(0.02 * math.sqrt(1 - zeta ** 2)) / (zeta * wn)


# --- noise ----------------------------------------------------------------------------

def test_noisy_first_order_settles_within_the_noise_bounds():
    tau, a = 0.2, 0.002          # uniform noise in [-a, a], 0.2 % of the step
    t = samples(20 * tau)
    rng = np.random.default_rng(5)
    y = first_order(t, 0.0, 0.0, 1.0, tau) + rng.uniform(-a, a, len(t))
    figures = step_figures(t, y, t_step_s=0.0, y_init_m=0.0, band=0.02)
    # |y - y_final| lies within exp(-t/tau) -+ 2a (both samples carry noise), and the
    # band 0.02 |y_final| within 0.02 (1 -+ a): surely outside until t_lo, surely
    # inside after t_hi, so the settling sample lies in [t_lo, t_hi + DT].
    e_end = math.exp(-20)
    t_lo = -tau * math.log(0.02 * (1 + a + e_end) + 2 * a + e_end)
    t_hi = -tau * math.log(0.02 * (1 - a - e_end) - 2 * a - e_end)
    assert figures.settled
    assert t_lo - EPS <= figures.settling_time_s <= t_hi + DT + EPS
    assert figures.final_m == pytest.approx(1.0, abs=a + e_end)


# --- not settled ----------------------------------------------------------------------

def test_a_response_still_moving_at_the_end_is_not_settled():
    tau = 10.0                    # observed for half a time constant
    t = samples(5.0)
    y = first_order(t, 0.0, 0.0, 0.1, tau)
    figures = step_figures(t, y, t_step_s=0.0, y_init_m=0.0, setpoint_m=0.1)
    assert not figures.settled
    assert figures.settling_time_s is None
    assert figures.rise_time_s is None and figures.overshoot_pct is None
    assert figures.steady_state_error_m is None
    assert figures.final_m == y[-1] and figures.peak_m == y[-1]   # measured, still given


@pytest.mark.parametrize('duration,settled', [(1.20, False), (1.25, True)])
def test_settled_needs_the_last_fifth_of_the_step_in_band(duration, settled):
    # A unit ramp that stops at 1 at t = 1 s enters the 2 % band after t = 0.98 s: it
    # is in band for (T - 0.98) s, which is at least T/5 exactly when T >= 1.225 s.
    t = samples(duration)
    y = np.minimum(t, 1.0)
    figures = step_figures(t, y, t_step_s=0.0, y_init_m=0.0)
    assert figures.settled is settled
    if settled:
        assert 0.98 < figures.settling_time_s <= 0.98 + DT + EPS
    else:
        assert figures.settling_time_s is None


def test_undefined_cases():
    t = samples(1.0)
    flat = step_figures(t, np.full(len(t), 0.05), t_step_s=0.0, y_init_m=0.05, setpoint_m=0.1)
    assert not flat.settled and flat.settling_time_s is None and flat.rise_time_s is None
    assert flat.final_m == 0.05
    empty = step_figures(t, np.zeros(len(t)), t_step_s=2.0, y_init_m=0.0)
    assert empty == StepFigures(None, None, None, None, None, None, settled=False)


@pytest.mark.parametrize('band', [0.0, 1.0, -0.1, 1.5, float('nan')])
def test_band_out_of_range_is_refused(band):
    t = samples(1.0)
    with pytest.raises(ValueError, match=r'band must be in \(0, 1\)'):
        step_figures(t, t, t_step_s=0.0, y_init_m=0.0, band=band)


# --- python-control ---------------------------------------------------------------------

@pytest.mark.parametrize('num,den', [
    ([100.0], [1.0, 6.0, 100.0]),                    # underdamped, zeta = 0.3
    ([-2.0], [0.5, 1.0]),                            # first order, negative gain
    ([5.0, 5.0], [1.0, 1.65, 5.0, 6.5, 2.0]),        # MATLAB's stepinfo example
    ([-1.0, 1.0], [1.0, 1.0, 1.0]),                  # non-minimum phase (undershoot)
], ids=['underdamped', 'negative', 'fourth-order', 'non-minimum-phase'])
def test_agrees_with_python_control_step_info_on_steps_from_zero(num, den):
    control = pytest.importorskip('control')
    t = np.arange(0.0, 60.0, 0.01)
    _, y = control.step_response(control.tf(num, den), T=t)
    # python-control: yfinal = last sample, figures at samples, "outside" when
    # |y/yfinal - 1| >= threshold, rise from the first sample >= 10 % to >= 90 %,
    # Peak = max |y|: our definitions with yinit = 0 and a positive-or-negative final.
    theirs = control.step_info(y, T=t, SettlingTimeThreshold=0.02)
    ours = step_figures(t, y, t_step_s=0.0, y_init_m=0.0, band=0.02)
    assert ours.settled
    assert ours.settling_time_s == pytest.approx(theirs['SettlingTime'], rel=1e-12)
    assert ours.rise_time_s == pytest.approx(theirs['RiseTime'], rel=1e-12)
    assert ours.overshoot_pct == pytest.approx(theirs['Overshoot'], rel=1e-9, abs=1e-12)
    assert ours.final_m == pytest.approx(theirs['SteadyStateValue'], rel=1e-12)
    # Their Peak is max|y|, ours the extreme in the step's direction: equal in magnitude
    # when the response does not swing further the other way.
    if np.max(np.sign(ours.final_m) * y) >= np.max(-np.sign(ours.final_m) * y):
        assert abs(ours.peak_m) == pytest.approx(theirs['Peak'], rel=1e-12)


# --- a whole run --------------------------------------------------------------------------

def synthetic_run(tau=0.15, steps=((0.5, 0.10), (4.0, 0.04), (8.0, 0.12)), duration=12.0,
                  axis_setpoints=True):
    """A run whose cylinders follow 90 % / 10 % of the setpoint as first-order lags."""
    t = samples(duration)

    def follow(share):
        y = np.zeros(len(t))
        start = 0.0
        for k, (t_k, x_k) in enumerate(steps):
            t_next = steps[k + 1][0] if k + 1 < len(steps) else np.inf
            inside = (t >= t_k) & (t < t_next)
            y[inside] = share * x_k + (start - share * x_k) * np.exp(-(t[inside] - t_k) / tau)
            if np.isfinite(t_next):
                start = share * x_k + (start - share * x_k) * math.exp(-(t_next - t_k) / tau)
        return y

    def axis(share):
        x = follow(share)
        return AxisSeries(t, x, np.gradient(x, t), np.full(len(t), 5e5), np.full(len(t), 1e5))

    times = np.array([s[0] for s in steps])
    totals = np.array([s[1] for s in steps])
    events = SetpointEvents(times, totals)
    extra = {}
    if axis_setpoints:
        extra = {'setpoint_a': SetpointEvents(times, 0.9 * totals),
                 'setpoint_b': SetpointEvents(times, 0.1 * totals)}
    return Run(a=axis(0.9), b=axis(0.1), setpoint=events, source='test', **extra)


def test_analyse_run_finds_every_step_and_analyses_a_b_and_total():
    tau = 0.15
    run = synthetic_run(tau)
    analysis = analyse_run(run)
    assert [s.t_step_s for s in analysis.steps] == [0.5, 4.0, 8.0]
    crossing = -tau * math.log(0.02)
    for step, (t_step, x) in zip(analysis.steps, ((0.5, 0.10), (4.0, 0.04), (8.0, 0.12))):
        assert step.setpoint_m == x
        assert step.setpoint_a_m == pytest.approx(0.9 * x)
        assert step.setpoint_b_m == pytest.approx(0.1 * x)
        for name, share in (('total', 1.0), ('a', 0.9), ('b', 0.1)):
            figures = getattr(step, name)
            assert figures.settled, name
            # Each step's window ends at the next step, where exp(-3.5/tau) ~ 1e-10: the
            # crossing is -tau ln(0.02) to 1e-8 s.
            assert crossing - 1e-6 <= figures.settling_time_s <= crossing + DT + 1e-6, name
            assert figures.final_m == pytest.approx(share * x, abs=1e-9)
            assert figures.steady_state_error_m == pytest.approx(0.0, abs=1e-9)


def test_json_has_exactly_the_shared_layout():
    run = synthetic_run()
    text = analyse_run(run).to_json()
    data = json.loads(text)
    assert set(data) == {'start_s', 'losses', 'notes', 'steps'}
    assert data['losses'] == {} and data['notes'] == []       # a clean run says so
    for step in data['steps']:
        assert set(step) == {'t_step_s', 't_step_from_start_s', 't_end_s', 'setpoint_m',
                             'total', 'a', 'b', 'warnings'}
        assert step['warnings'] == []
        for name in ('total', 'a', 'b'):
            assert set(step[name]) == FIGURE_KEYS
    assert 'NaN' not in text


def test_not_settled_is_null_in_json_and_said_in_the_table():
    run = synthetic_run(tau=0.15, steps=((0.5, 0.1), (11.9, 0.05)))  # last step: 0.1 s
    analysis = analyse_run(run)
    last = json.loads(analysis.to_json())['steps'][-1]
    assert last['total']['settling_time_s'] is None
    assert last['total']['final_m'] is not None
    assert 'not settled' in format_table(analysis)


def test_axes_without_setpoints_have_no_steady_state_error():
    analysis = analyse_run(synthetic_run(axis_setpoints=False))
    step = analysis.steps[0]
    assert step.setpoint_a_m is None and step.a.steady_state_error_m is None
    assert step.a.settled and step.total.steady_state_error_m is not None


def test_resent_setpoints_are_not_steps():
    run = synthetic_run(steps=((0.5, 0.1), (4.0, 0.04)))
    resent = SetpointEvents(np.array([0.0, 0.5, 2.0, 2.5, 4.0, 6.0]),
                            np.array([0.0, 0.1, 0.1, 0.1, 0.04, 0.04]))
    run = Run(a=run.a, b=run.b, setpoint=resent)
    changes = run.setpoint_changes()
    # t = 0: equals the position there (0), not a step; 2.0, 2.5, 6.0: unchanged.
    assert list(changes.t_s) == [0.5, 4.0]
    assert len(analyse_run(run).steps) == 2


def test_a_setpoint_latched_before_the_run_starts_its_step_at_the_first_sample():
    run = synthetic_run(steps=((0.5, 0.1),))
    t = run.a.t_s
    late = Run(a=AxisSeries(t[500:], *(getattr(run.a, f)[500:] for f in
                                        ('position_m', 'velocity_m_s', 'pressure_cap_pa',
                                         'pressure_rod_pa'))),
               b=AxisSeries(t[500:], *(getattr(run.b, f)[500:] for f in
                                       ('position_m', 'velocity_m_s', 'pressure_cap_pa',
                                        'pressure_rod_pa'))),
               setpoint=SetpointEvents(np.array([0.2]), np.array([0.1])))
    (step,) = analyse_run(late).steps
    assert step.t_step_s == t[500] == 0.5          # not 0.2: no sample says it began then
    assert step.total.settled


def test_truncated_run_is_said_in_json_and_table():
    run = synthetic_run()
    cut = Run(a=run.a, b=run.b, setpoint=run.setpoint, truncated=True)
    analysis = analyse_run(cut)
    assert isinstance(analysis, RunAnalysis) and analysis.truncated
    assert json.loads(analysis.to_json())['truncated'] is True
    assert 'TRUNCATED' in format_table(analysis)


def test_analyse_run_refuses_a_band_out_of_range():
    with pytest.raises(ValueError, match='band'):
        analyse_run(synthetic_run(), band=1.0)
