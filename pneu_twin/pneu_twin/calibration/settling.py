"""The settling time of an offline step's total position: the figure ``pneu analyse``
gives, without the rest of the analysis.

A table calibration asks one number of every run: the settling time of X = x_a + x_b.
:func:`~pneu_twin.model.closed_loop.settling_time_s` answers it through the whole run
analysis (A, B and X, every figure, a recording's integrity checks): 3.2 ms of a 5 s
run's ~30 ms.  For an offline run of a step at t = 0 that analysis reduces to one
call of :func:`~pneu_twin.analysis.step.step_figures` on X (the definition itself, not
a copy of it): the setpoint events are the scenario's one event at t = 0, the clock is
uniform so there are no gaps, the step runs from the first sample to the last, and
the position before it is the first sample.  :func:`total_settling_time_s` makes that
call, with the arguments the analysis passes, when those conditions hold (checked on
the run, not assumed) and asks ``settling_time_s`` otherwise; it gives the same
number, or None, for every run (tested against ``settling_time_s`` on runs that
settle, settle late, overshoot and never settle).  0.4 ms instead of 3.2 ms.

``PNEU_SETTLING_PATH=analysis`` in the environment keeps the full analysis for every
run (the same numbers, the time a fit took before).  It is read once, when this module
is imported (processes forked later inherit it); :func:`analysis_path` switches it
within this process, as ``benchmarks/bench_calibration.py`` does for its baseline.
"""
from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

from ..analysis.integrity import find_gaps
from ..analysis.step import DEFAULT_HOLD_FRACTION, step_figures
from ..model.closed_loop import SimulationResult, settling_time_s
from ..run import MIN_STEP_M

BASELINE_ENV = 'PNEU_SETTLING_PATH'
# Read once: a fit takes thousands of settling times, each would read the environment.
_analysis_path = [os.environ.get(BASELINE_ENV) == 'analysis']


def analysis_path_on() -> bool:
    """True while every settling time goes through the full run analysis."""
    return _analysis_path[0]


@contextmanager
def analysis_path(enabled: bool = True) -> Iterator[None]:
    """Within the block, take every settling time through the full run analysis
    (``enabled``) or the short path where it applies (not ``enabled``), in this
    process and in the processes it forks meanwhile; the setting before is restored."""
    before = _analysis_path[0]
    _analysis_path[0] = enabled
    try:
        yield
    finally:
        _analysis_path[0] = before


def total_settling_time_s(result: SimulationResult, band: float) -> float | None:
    """Settling time [s] of the total position after the scenario's step, exactly
    :func:`~pneu_twin.model.closed_loop.settling_time_s` (module docs).

    :param result: an offline run.
    :param band: settling band, fraction of the step [-], in (0, 1).
    :returns: None when X does not settle within the run (or there is no step).
    """
    scenario, t = result.scenario, result.t_s
    x = result.total_m
    if _analysis_path[0] \
            or not (0.0 < band < 1.0) or scenario.t_step_s != 0.0 or len(t) < 3 or t[0] != 0.0 \
            or not abs(scenario.setpoint_m - float(x[0])) > 2.0 * MIN_STEP_M \
            or find_gaps(t)[1]:
        # not the plain case (or a band the analysis refuses): the full analysis decides
        return settling_time_s(result, band)
    return step_figures(t, x, t_step_s=0.0, y_init_m=float(x[0]),
                        setpoint_m=float(scenario.setpoint_m), band=band,
                        hold_fraction=DEFAULT_HOLD_FRACTION, gaps_s=[],
                        t_end_s=float(t[-1])).settling_time_s
