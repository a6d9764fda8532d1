"""Markdown report of a graph study: the twin's trials beside the paper's Table IV,
graph vs offline, then the Taguchi analysis, the confirmation and the factorial check."""
from __future__ import annotations

from collections.abc import Sequence

from .taguchi_report import format_markdown_report


def _s(value: float | None, spec: str = '.3f') -> str:
    return 'not settled' if value is None else format(value, spec)


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header),
            *('| ' + ' | '.join(row) + ' |' for row in rows)]


def _trials(result) -> list[str]:
    offline = {c.key: c for c in result.offline}
    rows = []
    for trial in result.trials:
        paper = (f'{result.paper_settling_time_s[trial.number - 1]:g}'
                 if trial.number is not None else '-')
        name = str(trial.number) if trial.number is not None else trial.key
        if not trial.ok:
            rows.append([name, *(str(v) for v in trial.levels), 'FAILED', '-', '-', paper, '-'])
            continue
        check = offline.get(trial.key)
        response = f'{trial.response_s:.3f}' + ('' if trial.settled else ' (censored)')
        rows.append([name, *(str(v) for v in trial.levels), _s(trial.settling_time_s), response,
                     _s(check.offline_settling_time_s) if check else '-', paper,
                     f'{check.max_position_gap_m:.2g}' if check else '-'])
    sc = result.scenario
    return [f'# L9 study through the twin: settling time of X, 0 -> {sc.setpoint_m * 1e3:g} mm',
            '', f'Base parameters `{result.base_params}` with the Table II sizes; each trial ran '
            f'through the ROS graph in lock-step sim time for {sc.duration_s:g} s (control '
            f'period {sc.period_s * 1e3:g} ms), recorded to `trial-N.mcap` and analysed from the '
            'bag (2 % band). A trial that does not settle within the run is given the run '
            'duration as its response (censored: a lower bound).', '',
            *_table(['trial', 'P1', 'P2', 'P3', 'P4', 'graph settling [s]', 'response [s]',
                     'offline settling [s]', 'paper Table IV [s]', 'graph - offline max |dx| [m]'],
                    rows)]


def _confirmation(c) -> list[str]:
    if c is None:
        return []
    levels = ', '.join(f'P{i} = {v}' for i, v in enumerate(c.levels, start=1))
    measured = ('FAILED: ' + c.failure if c.measured_s is None else
                f'{c.measured_s:.3f} s' + ('' if c.settled else ' (not settled: censored)'))
    lines = ['## Confirmation run at the predicted optimum', '', f'- levels: {levels} ({c.source})',
             f'- predicted (additive, mean response): {c.predicted_s:.3f} s; from the predicted '
             f'S/N: {c.predicted_from_sn_s:.3f} s', f'- measured through the graph: {measured}']
    if c.error_s is not None:
        lines.append(f'- measured - predicted: {c.error_s:+.3f} s')
    return lines


def _factorial(f) -> list[str]:
    if f is None:
        return []
    top = ', '.join(f'{"".join(map(str, levels))}: {_s(value)} s' for levels, value in f.top)
    return ['## Full-factorial check (offline batch, 81 combinations)', '',
            f'- true optimum: levels {"".join(map(str, f.true_optimum_levels))}, settling '
            f'{_s(f.true_optimum_settling_time_s)} s',
            f'- L9 optimum {"".join(map(str, f.l9_optimum_levels))}: settling '
            f'{_s(f.l9_optimum_settling_time_s)} s, rank {f.l9_optimum_rank} of {f.combinations}, '
            f'{f.gap_s:.3f} s behind the true optimum'
            + (' (the same combination)' if f.matches else ''),
            f'- {f.not_settled} of {f.combinations} combinations do not settle within the run',
            f'- best five (levels P1P2P3P4): {top}', f'- batch wall time {f.wall_s:.1f} s']


def format_study_report(result) -> str:
    """The whole study as Markdown (``report.md``)."""
    sections = [_trials(result)]
    if result.failures or result.notes:
        sections.append(['## Failures and notes', '',
                         *(f'- FAILED {line}' for line in result.failures),
                         *(f'- {line}' for line in result.notes)])
    sections += [_confirmation(result.confirmation), _factorial(result.factorial)]
    text = '\n\n'.join('\n'.join(section) for section in sections if section) + '\n'
    if result.analysis is not None:
        taguchi = format_markdown_report(
            result.analysis, title="Taguchi analysis of the twin's L9 settling times")
        # One level down, so the study keeps a single top heading.
        text += '\n' + '\n'.join('#' + line if line.startswith('#') else line
                                   for line in taguchi.splitlines()) + '\n'
    return text
