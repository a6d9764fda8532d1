"""Markdown report of a :class:`~.taguchi_results.TaguchiAnalysis`, laid out like the paper's tables."""
from __future__ import annotations

from collections.abc import Sequence

from .taguchi_results import AnovaTable, ResponseTable, TaguchiAnalysis


def _number(value: float | None, spec: str = '.6g') -> str:
    return '-' if value is None else format(value, spec)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(row) + ' |' for row in rows]
    return lines


def _trials_section(analysis: TaguchiAnalysis) -> list[str]:
    runs_per_trial = len(analysis.responses[0])
    response_header = f'{analysis.response_name} [{analysis.response_unit}]'
    if runs_per_trial > 1:
        response_header = f'mean {response_header} ({runs_per_trial} runs)'
    rows = [[str(trial), *(str(level) for level in levels), _number(mean), _number(sn, '.5f')]
            for trial, (levels, mean, sn) in enumerate(
                zip(analysis.design_levels, analysis.mean_response, analysis.sn_db), start=1)]
    return ['## Trials', '', *markdown_table(
        ['trial', *analysis.factor_names, response_header, 'S/N [dB]'], rows)]


def response_section(title: str, table: ResponseTable, level_count: int) -> list[str]:
    rows = [[str(level), *(_number(means[level - 1], '.5f') for means in table.level_means)]
            for level in range(1, level_count + 1)]
    rows.append(['Delta', *(_number(delta, '.5f') for delta in table.delta)])
    rows.append(['Rank', *(str(rank) for rank in table.rank)])
    return [f'## {title}: {table.quantity}', '',
            *markdown_table(['level', *table.factor_names], rows)]


def _optimum_section(analysis: TaguchiAnalysis) -> list[str]:
    prediction = analysis.prediction
    levels = ', '.join(f'{name} = {level}' for name, level in
                       zip(analysis.factor_names, analysis.optimal_levels))
    ran = (f'these levels ran as trial {prediction.trial_in_design}'
           if prediction.trial_in_design is not None
           else 'these levels are not among the trials: a confirmation run is needed')
    unit = analysis.response_unit
    return ['## Optimum (highest mean S/N per factor)', '', f'- levels: {levels}',
            f'- additive prediction: S/N {prediction.sn_db:.5f} dB, {analysis.response_name} '
            f'{prediction.response:.6g} {unit} (RMS implied by the S/N: '
            f'{prediction.response_from_sn:.6g} {unit})', f'- {ran}']


def anova_section(title: str, table: AnovaTable) -> list[str]:
    rows = [[row.source, str(row.df), _number(row.seq_ss, '.5f'), _number(row.adj_ss, '.5f'),
             _number(row.adj_ms, '.5f'), _number(row.f_value, '.4f'), _number(row.p_value, '.4f'),
             _number(row.contribution_percent, '.2f')]
            for row in (*table.factors, table.error)]
    rows.append(['Total', str(table.total_df), _number(table.total_ss, '.5f'), '', '', '', '',
                 '100.00'])
    lines = [f'## {title}', '', f'Model: {table.model}.', '',
             *markdown_table(['source', 'DF', 'Seq SS', 'Adj SS', 'Adj MS', 'F', 'P',
                               '% contribution'], rows)]
    return lines + (['', f'Note: {table.note}.'] if table.note else [])


def format_markdown_report(analysis: TaguchiAnalysis, title: str | None = None) -> str:
    """The analysis as a Markdown document: trials, response tables, optimum, ANOVAs.

    :param analysis: the result of :func:`~.taguchi.analyse_taguchi`.
    :param title: first heading; default names the response.
    """
    unit = analysis.response_unit
    heading = title or (f'Taguchi analysis of {analysis.response_name} (smaller is better)')
    sections = [
        [f'# {heading}', '',
         f'{len(analysis.design_levels)} trials, {len(analysis.factor_names)} factors at '
         f'{analysis.level_count} levels; S/N = -10 log10(mean(y^2)) with y in {unit}. '
         f'Sums of squares are in {unit}^2.'],
        _trials_section(analysis),
        response_section('Response table', analysis.sn_table, analysis.level_count),
        response_section('Response table', analysis.mean_table, analysis.level_count),
        _optimum_section(analysis),
        anova_section(f'ANOVA of {analysis.response_name}, numeric covariates (as the paper)',
                       analysis.numeric_anova),
        anova_section(f'ANOVA of {analysis.response_name}, categorical factors',
                       analysis.categorical_anova),
    ]
    if analysis.categorical_anova_pooled is not None:
        pooled = ', '.join(analysis.categorical_anova_pooled.pooled_into_error)
        sections.append(anova_section(
            f'ANOVA of {analysis.response_name}, categorical factors, {pooled} pooled',
            analysis.categorical_anova_pooled))
    return '\n\n'.join('\n'.join(section) for section in sections) + '\n'
