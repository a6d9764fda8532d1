"""Markdown report of a robust-design study (:class:`~.robust_study.RobustResult`)."""
from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from .robust_noise import describe
from .taguchi_report import anova_section, markdown_table, response_section

if TYPE_CHECKING:
    from .robust_study import RobustResult


def _levels(levels: Sequence[int]) -> str:
    return ''.join(str(v) for v in levels)


def _cell(value: float, settled: bool) -> str:
    return f'{value:.3f}' + ('' if settled else '*')


def _header(result: RobustResult) -> list[str]:
    c = result.config
    engine = result.engine
    return [
        '# Robust design of the sizes: settling time of X under noise', '',
        f'Base parameters `{c.params}`; inner array {c.inner} of the four sizes (Table II), '
        f'outer array {c.outer} of the noise factors from `{result.noise.source}`: '
        f'{len(result.inner)} x {len(result.outer)} = {len(result.inner) * len(result.outer)} '
        f'offline closed-loop runs of {c.duration_s:g} s, settling band {c.band * 100:g} % of '
        f'the move (engine: {engine["kind"]}, {engine["workers"]} worker(s)).', '',
        'S/N (smaller is better) over the outer runs: -10 log10(mean(y^2)), y in s. A run '
        f'that does not settle within {c.duration_s:g} s counts as {c.duration_s:g} s '
        '(censored, marked *).', '',
        '## Noise factors', '', *(f'- {line}' for line in describe(result.noise, result.outer)),
        '', *markdown_table(
            ['outer run', 'levels', *result.outer[0].values.keys()],
            [[str(o.run), _levels(o.levels), *(f'{v:g}' for v in o.values.values())]
             for o in result.outer])]


def _trials(result: RobustResult) -> list[str]:
    rows = []
    for n, (levels, times, settled, sn, mean, std) in enumerate(zip(
            result.inner, result.settling_times_s, result.settled, result.sn_db,
            result.mean_s, result.std_s), start=1):
        rows.append([str(n), _levels(levels), *(_cell(t, s) for t, s in zip(times, settled)),
                     f'{sn:.3f}', f'{mean:.3f}', f'{std:.3f}'])
    return ['## Settling time [s] of each trial under each noise condition', '',
            *markdown_table(['trial', 'P1P2P3P4', *(f'N{o.run}' for o in result.outer),
                              'S/N [dB]', 'mean [s]', 'std [s]'], rows)]


def _confirmations(result: RobustResult) -> list[str]:
    if not result.confirmations:
        return []
    rows = [[c.label, _levels(c.levels), f'{c.sn_db:.3f}', f'{c.predicted_sn_db:.3f}',
             f'{c.mean_s:.3f}', f'{c.predicted_mean_s:.3f}', f'{c.std_s:.3f}', f'{c.worst_s:.3f}',
             str(sum(not s for s in c.settled))] for c in result.confirmations]
    detail = [[_levels(c.levels), *(_cell(t, s) for t, s in zip(c.settling_times_s, c.settled))]
              for c in result.confirmations]
    return ['## Confirmation runs under every noise condition', '',
            *markdown_table(['what', 'P1P2P3P4', 'S/N [dB]', 'predicted S/N', 'mean [s]',
                              'predicted mean', 'std [s]', 'worst [s]', 'not settled'], rows),
            '', *markdown_table(['P1P2P3P4', *(f'N{o.run}' for o in result.outer)], detail)]


def _verdict(result: RobustResult) -> list[str]:
    robust, fastest = result.optimum, result.fastest
    lines = ['## Verdict', '',
             f'- most robust (highest mean S/N per factor): {_levels(robust)}',
             f'- fastest on average (lowest mean settling time per factor): {_levels(fastest)}',
             '- they ' + ('are the same sizes' if robust == fastest else 'differ: speed on '
                         'average and insensitivity to noise call for other sizes')]
    best_trial = max(range(len(result.inner)), key=lambda i: result.sn_db[i])
    fast_trial = min(range(len(result.inner)), key=lambda i: result.mean_s[i])
    lines.append(f'- among the nine trials: highest S/N trial {best_trial + 1} '
                 f'({_levels(result.inner[best_trial])}, {result.sn_db[best_trial]:.3f} dB), '
                 f'lowest mean trial {fast_trial + 1} ({_levels(result.inner[fast_trial])}, '
                 f'{result.mean_s[fast_trial]:.3f} s)')
    by_levels = {c.levels: c for c in result.confirmations}
    paper = by_levels.get((3, 3, 1, 2))
    mine = by_levels.get(tuple(robust))
    if paper is not None and mine is not None:
        if mine is paper:
            lines.append("- the robust optimum is the paper's nominal optimum 3312")
        else:
            lines.append(f"- robust optimum against the paper's nominal optimum 3312 under the "
                         f'same noise: S/N {mine.sn_db:.3f} vs {paper.sn_db:.3f} dB '
                         f'({mine.sn_db - paper.sn_db:+.3f} dB), mean {mine.mean_s:.3f} vs '
                         f'{paper.mean_s:.3f} s, worst case {mine.worst_s:.3f} vs '
                         f'{paper.worst_s:.3f} s')
    return lines + [f'- note: {note}' for note in result.notes]


def format_robust_report(result: RobustResult) -> str:
    """The study as Markdown: noise, responses, response tables, ANOVAs, optima, verdict."""
    a = result.analysis
    sn_anova = result.sn_anova
    pooled = ', '.join(sn_anova['categorical_pooled'].pooled_into_error)
    sections = [
        _header(result), _trials(result), _verdict(result), _confirmations(result),
        response_section('Response table', a.sn_table, a.level_count),
        response_section('Response table', a.mean_table, a.level_count),
        anova_section('ANOVA of the S/N ratio, categorical factors', sn_anova['categorical']),
        anova_section(f'ANOVA of the S/N ratio, categorical factors, {pooled} pooled',
                       sn_anova['categorical_pooled']),
        anova_section('ANOVA of the S/N ratio, numeric covariates (as the paper)',
                       sn_anova['numeric']),
        anova_section('ANOVA of the settling time (every run an observation), categorical '
                       'factors', a.categorical_anova),
        anova_section('ANOVA of the settling time, numeric covariates', a.numeric_anova),
    ]
    return '\n\n'.join('\n'.join(section) for section in sections if section) + '\n'
