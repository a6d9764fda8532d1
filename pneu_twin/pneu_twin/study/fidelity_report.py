"""The fidelity study's outputs: the JSON document, a Markdown report and a plot."""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

from .fidelity_regime import RegimeMap
from .fidelity_runner import ReadingResult, table_iv_s


def paper_summary() -> dict[str, Any]:
    """The paper's own Taguchi figures from Table IV (optimum, ranking, F of P1)."""
    from .sizes import FACTORS, paper_trials
    from .taguchi import analyse_taguchi
    analysis = analyse_taguchi(paper_trials(), table_iv_s())
    order = sorted(range(4), key=lambda j: (analysis.sn_table.rank[j], j))
    means = analysis.mean_table.level_means[0]
    table = table_iv_s()
    mean = sum(table) / len(table)
    return {'optimum': list(analysis.optimal_levels), 'ranking': [FACTORS[j] for j in order],
            'f_p1': analysis.numeric_anova.factors[0].f_value,
            'p1_effect_s': means[2] - means[0],
            # the RMSE of predicting Table IV's mean for every trial: a reading above it
            # predicts the table worse than a constant
            'rmse_of_the_mean_s': math.sqrt(sum((t - mean) ** 2 for t in table) / len(table))}


def study_dict(results: Sequence[ReadingResult], maps: Sequence[RegimeMap] | None,
               wall_s: float, conditions: dict[str, Any]) -> dict[str, Any]:
    """The JSON document: ``table_iv_s``, ``readings`` (required keys first), extras."""
    out: dict[str, Any] = {'table_iv_s': table_iv_s(), 'paper': paper_summary(),
                           'readings': [r.to_dict() for r in results],
                           'conditions': conditions, 'wall_s': wall_s}
    if maps is not None:
        out['regime_map'] = [m.to_dict() for m in maps]
    return out


def _clean(value: Any) -> Any:
    """Strict JSON: non-finite floats become null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def to_json(document: dict[str, Any]) -> str:
    return json.dumps(_clean(document), indent=2, allow_nan=False)


def _t(value: float | None, digits: int = 3) -> str:
    return '-' if value is None else f'{value:.{digits}f}'


def _levels(levels: Sequence[int] | None) -> str:
    return '-' if levels is None else ''.join(str(v) for v in levels)


def readings_table(results: Sequence[ReadingResult]) -> list[str]:
    lines = ['| reading | RMSE [s] | not settled | optimum | ranking | F(P1) | P1 effect [s] '
             '| sticks | plausible |',
             '|---|---|---|---|---|---|---|---|---|']
    for r in results:
        plaus = '-' if r.plausible is None else ('yes' if r.plausible else 'no')
        lines.append(f'| {r.name} | {_t(r.rmse_s)} | {"-" if r.unsettled is None else r.unsettled}'
                     f' | {_levels(r.optimum)} | {" ".join(r.ranking or []) or "-"} '
                     f'| {_t(r.f_p1, 2)} | {_t(r.p1_effect_s, 2)} '
                     f'| {"-" if r.sticks is None else r.sticks} | {plaus} |')
    return lines


def settling_table(results: Sequence[ReadingResult]) -> list[str]:
    lines = ['| reading | ' + ' | '.join(str(i) for i in range(1, 10)) + ' |',
             '|---|' + '---|' * 9,
             '| Table IV | ' + ' | '.join(f'{t:g}' for t in table_iv_s()) + ' |']
    for r in results:
        if r.settling_times_s is None:
            continue
        lines.append(f'| {r.name} | ' + ' | '.join('n.s.' if t is None else f'{t:.2f}'
                                                   for t in r.settling_times_s) + ' |')
    return lines


def markdown_report(document: dict[str, Any], results: Sequence[ReadingResult],
                    maps: Sequence[RegimeMap] | None) -> str:
    paper = document['paper']
    lines = ['# The twin beside the paper: `pneu fidelity`', '',
             f'Table IV (paper): optimum {_levels(paper["optimum"])}, ranking '
             f'{" ".join(paper["ranking"])}, F(P1) = {paper["f_p1"]:.1f}, P1 effect '
             f'{paper["p1_effect_s"]:.2f} s.  Settling of X, 2 % band, 0 -> 100 mm, 5 s; '
             'a trial that does not settle counts as 5 s in the RMSE and the Taguchi analysis. '
             f'Predicting the table\'s mean for every trial gives an RMSE of '
             f'{paper["rmse_of_the_mean_s"]:.3f} s.',
             '', '## Readings', '', *readings_table(results), '',
             '## Settling times [s] (n.s. = not settled)', '', *settling_table(results), '',
             '## Why', '']
    for r in results:
        fitted = ''
        if r.fit is not None:
            fitted = ' Fitted: ' + ', '.join(f'{name.split(".")[-1]} {v["value"]:.4g}'
                                             + (' (at bound)' if v['at_bound'] else '')
                                             for name, v in r.fit['free'].items()) + '.'
        lines.append(f'- **{r.name}** ({r.summary}): {r.why}.{fitted}')
    if maps:
        lines += ['', '## Regime map: P1 effect [s] (negative = larger A faster)', '']
        for m in maps:
            lines += [f'Area unit {m.area_unit_m2:g} m^2; Coulomb {m.coulomb_n:.3g} N, '
                      f'break-away {m.breakaway_n:.3g} N; rows: C x paper C, columns: '
                      'viscous [N s/m]; (k) = k of 9 trials not settled.', '',
                      '| C factor | ' + ' | '.join(f'{f:g}' for f in m.viscous_n_s_m) + ' |',
                      '|---|' + '---|' * len(m.viscous_n_s_m)]
            for factor, row, uns in zip(m.capacity_factors, m.p1_effect_s, m.unsettled):
                lines.append(f'| {factor:g} | ' + ' | '.join(
                    f'{e:+.2f}' + (f' ({u})' if u else '') for e, u in zip(row, uns)) + ' |')
            lines.append('')
    lines += ['', f'Wall time: {document["wall_s"]:.0f} s.', '']
    return '\n'.join(lines)


def plot_study(path: str, results: Sequence[ReadingResult],
               maps: Sequence[RegimeMap] | None) -> None:
    """Settling times against Table IV (the preset readings and the best fitted ones), and
    the regime maps as heat maps."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    evaluated = [r for r in results if r.settling_times_s is not None]
    shown = [r for r in evaluated if r.name in ('paper', 'paper-fit')]
    fitted = sorted((r for r in evaluated if r not in shown), key=lambda r: r.rmse_s)
    shown += fitted[:3]
    n_maps = len(maps or [])
    fig, axes = plt.subplots(1, 1 + n_maps, figsize=(6 + 4.5 * n_maps, 4.5), squeeze=False)
    ax = axes[0][0]
    trials = list(range(1, 10))
    ax.plot(trials, table_iv_s(), 'k-o', lw=2, label='Table IV (paper)')
    for r in shown:
        y = [5.0 if t is None else t for t in r.settling_times_s]
        ax.plot(trials, y, '--o', ms=4, label=f'{r.name} (RMSE {r.rmse_s:.2f} s)')
    ax.set_xlabel('L9 trial')
    ax.set_ylabel('settling time of X [s] (not settled = 5)')
    ax.set_xticks(trials)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    for j, m in enumerate(maps or [], start=1):
        ax = axes[0][j]
        data = [[e for e in row] for row in m.p1_effect_s]
        lim = max(abs(e) for row in data for e in row) or 1.0
        image = ax.imshow(data, cmap='RdBu_r', vmin=-lim, vmax=lim, origin='lower',
                          aspect='auto')
        ax.set_xticks(range(len(m.viscous_n_s_m)), [f'{f:g}' for f in m.viscous_n_s_m])
        ax.set_yticks(range(len(m.capacity_factors)), [f'{f:g}' for f in m.capacity_factors])
        ax.set_xlabel('viscous friction [N s/m]')
        ax.set_ylabel('valve capacity C x K_p / paper\'s')
        ax.set_title(f'P1 effect [s], areas x {m.area_unit_m2:g} m^2\n(blue: larger A faster)',
                     fontsize=9)
        for (row, col), value in _cells(data):
            ax.text(col, row, f'{value:+.1f}', ha='center', va='center', fontsize=7)
        fig.colorbar(image, ax=ax)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _cells(data: list[list[float]]):
    for row, values in enumerate(data):
        for col, value in enumerate(values):
            yield (row, col), value
