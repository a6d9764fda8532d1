"""The analysis of a run as a plain-text table (millimetres and seconds, for reading).

A wall-clock bag (stamps since 1970) is shown in seconds from its first state, with
that instant given once as a date; the JSON keeps the absolute stamps.
"""
from __future__ import annotations

from datetime import datetime, timezone

from .run_analysis import RunAnalysis, StepAnalysis
from .step import DEFAULT_HOLD_FRACTION, StepFigures

_COLUMNS = ('settling [s]', 'rise [s]', 'overshoot [%]', 'peak [mm]', 'final [mm]',
            'ss error [mm]')
_WIDTH = 15


def _cell(value: float | None, scale: float, digits: int) -> str:
    return '-' if value is None else f'{value * scale:.{digits}f}'


def _row(label: str, figures: StepFigures) -> str:
    settling = ('unknown' if figures.settled is None else 'not settled' if not figures.settled
                else _cell(figures.settling_time_s, 1.0, 3))
    cells = (settling, _cell(figures.rise_time_s, 1.0, 3),
             _cell(figures.overshoot_pct, 1.0, 2), _cell(figures.peak_m, 1e3, 3),
             _cell(figures.final_m, 1e3, 3), _cell(figures.steady_state_error_m, 1e3, 3))
    return f'  {label:<9}' + ''.join(f'{cell:>{_WIDTH}}' for cell in cells)


def _mm(value: float | None) -> str:
    return '-' if value is None else f'{value * 1e3:.3f} mm'


def _step_block(number: int, step: StepAnalysis, origin_s: float) -> list[str]:
    head = (f'step {number} at t = {step.t_step_s - origin_s:.3f} s: setpoint X = '
            f'{_mm(step.setpoint_m)} (A {_mm(step.setpoint_a_m)}, B {_mm(step.setpoint_b_m)}),'
            f' until t = {step.t_end_s - origin_s:.3f} s')
    lines = [head, f'  {"":<9}' + ''.join(f'{c:>{_WIDTH}}' for c in _COLUMNS),
             _row('total X', step.total), _row('A', step.a), _row('B', step.b)]
    lines += [f'  WARNING: {warning}' for warning in step.warnings]
    return lines


def format_table(analysis: RunAnalysis) -> str:
    """The figures of every step, one block per step; says so when the run was truncated."""
    lines = []
    if analysis.source:
        lines.append(f'run: {analysis.source}')
    if analysis.truncated:
        lines.append('TRUNCATED: the recording ends early; figures cover what was readable')
    if analysis.tail is not None:      # a recording: is the run's end in it?
        lines.append(('WARNING: ' if analysis.tail.status == 'incomplete' else '')
                     + analysis.tail.line)
    lines += [f'note: {note}' for note in analysis.notes]
    origin = 0.0
    if analysis.wall_clock:
        origin = analysis.origin_s
        start = datetime.fromtimestamp(origin, tz=timezone.utc).isoformat(timespec='milliseconds')
        lines.append(f'times: wall clock, in seconds from the first state ({start}, '
                     f'stamp {origin:.3f} s)')
    lines.append(f'settling band: {analysis.band * 100:g} % of each step; settled = in band '
                 f'over the last {DEFAULT_HOLD_FRACTION * 100:g} % of the step')
    for number, step in enumerate(analysis.steps, start=1):
        lines.append('')
        lines.extend(_step_block(number, step, origin))
    if not analysis.steps:
        lines.append('no setpoint change: nothing to analyse')
    return '\n'.join(lines)
