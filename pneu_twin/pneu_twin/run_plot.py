"""The run plot (the paper's Fig. 3) as a PNG: positions with setpoint, band and
settling instants above, the four chamber pressures below.

ROS-free.  matplotlib is imported inside :func:`plot_run`, so the analysis and the
readers do not need it; the figure is drawn on an Agg canvas of its own, never through
pyplot, so it needs no display and leaves the backend of the calling process alone.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .analysis import RunAnalysis
from .run import Run

# Times beyond this [s] are wall-clock (epoch) stamps: plotted from the first sample.
_EPOCH_LIKE_S = 1e5


def _time_origin(run: Run) -> float:
    first = min((float(s.t_s[0]) for s in (run.a, run.b) if len(s.t_s)), default=0.0)
    return first if first > _EPOCH_LIKE_S else 0.0


def _setpoint_steps(run: Run, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    """The total setpoint as a staircase up to ``t_end`` (for ``drawstyle='steps-post'``)."""
    sp = run.setpoint
    return np.append(sp.t_s, t_end), np.append(sp.position_m, sp.position_m[-1:])


def plot_run(run: Run, analysis: RunAnalysis, path: str | Path, dpi: int = 120) -> Path:
    """Write the run plot.

    :param run: the run (bag or simulation).
    :param analysis: its :func:`~pneu_twin.analysis.analyse_run` result (band and
        settling instants).
    :param path: PNG file to write; its folder must exist.
    :param dpi: resolution [dots per inch].
    :returns: the path written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    origin = _time_origin(run)
    mm = 1e3
    figure = Figure(figsize=(9.0, 7.0), layout='constrained')
    FigureCanvasAgg(figure)
    positions, pressures = figure.subplots(2, 1, sharex=True, height_ratios=(3, 2))

    t_total, x_total = run.total_position_m()
    positions.plot(t_total - origin, x_total * mm, color='black', label='total X = x_a + x_b')
    positions.plot(run.a.t_s - origin, run.a.position_m * mm, color='tab:blue', label='A (x_a)')
    positions.plot(run.b.t_s - origin, run.b.position_m * mm, color='tab:orange',
                   label='B (x_b)')
    t_last = float(t_total[-1]) if len(t_total) else 0.0
    if len(run.setpoint.t_s):
        t_sp, x_sp = _setpoint_steps(run, max(t_last, float(run.setpoint.t_s[-1])))
        positions.plot(t_sp - origin, x_sp * mm, color='grey', linestyle='--',
                       drawstyle='steps-post', label='setpoint X')
    band_labelled = settle_labelled = False
    for step in analysis.steps:
        total = step.total
        if total.final_m is None:
            continue
        if not total.settled:
            # The band is around a steady state; without one there is none to draw.
            # (None: a gap in the data leaves it unknown; the step's warnings say why.)
            label = 'X not settled' if total.settled is False else 'X settling unknown (gap)'
            positions.annotate(label, (step.t_end_s - origin, total.final_m * mm),
                               textcoords='offset points', xytext=(-70, 8), fontsize=8,
                               color='firebrick')
            continue
        half_width = analysis.band * abs(total.final_m - run.position_at('total', step.t_step_s))
        positions.fill_between([step.t_step_s - origin, step.t_end_s - origin],
                               (total.final_m - half_width) * mm,
                               (total.final_m + half_width) * mm, color='green', alpha=0.15,
                               linewidth=0, label=None if band_labelled else
                               f'±{analysis.band * 100:g} % band')
        band_labelled = True
        if total.settling_time_s is not None:
            t_settle = step.t_step_s + total.settling_time_s - origin
            positions.axvline(t_settle, color='green', linestyle=':',
                              label=None if settle_labelled else 'settled (X)')
            positions.annotate(f't_s = {total.settling_time_s:.3f} s',
                               (t_settle, total.final_m * mm), textcoords='offset points',
                               xytext=(4, -14), fontsize=8, color='green')
            settle_labelled = True
    positions.set_ylabel('position [mm]')
    title = 'Step response' + (' (TRUNCATED recording)' if analysis.truncated else '')
    positions.set_title(title)
    positions.grid(True, alpha=0.3)
    positions.legend(loc='best', fontsize=8)

    mpa = 1e-6
    for series, axis, colour in ((run.a, 'A', 'tab:blue'), (run.b, 'B', 'tab:orange')):
        pressures.plot(series.t_s - origin, series.pressure_cap_pa * mpa, color=colour,
                       label=f'{axis} cap side')
        pressures.plot(series.t_s - origin, series.pressure_rod_pa * mpa, color=colour,
                       linestyle='--', label=f'{axis} rod side')
    pressures.set_ylabel('pressure [MPa abs]')
    pressures.set_xlabel('time [s]' if origin == 0.0 else 'time since the first sample [s]')
    pressures.grid(True, alpha=0.3)
    pressures.legend(loc='best', fontsize=8, ncols=2)

    out = Path(path)
    figure.savefig(out, dpi=dpi, format='png')
    return out
