"""The robust study's main effects: S/N (left) and mean settling time (right) side by side.

Drawn on an Agg canvas of its own (no pyplot, no display), matplotlib imported inside.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .robust_study import RobustResult


def plot_robust_effects(result: RobustResult, png_path: str | Path, dpi: int = 120) -> Path:
    """Write the main-effects plot of a :class:`~.robust_study.RobustResult`.

    :param result: the study result.
    :param png_path: PNG to write; its folder must exist.
    :param dpi: resolution [dots per inch].
    :returns: the path written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    analysis = result.analysis
    figure = Figure(figsize=(12.0, 3.6), layout='constrained')
    FigureCanvasAgg(figure)
    left, right = figure.subfigures(1, 2)
    panels = ((left, analysis.sn_table, sum(analysis.sn_db) / len(analysis.sn_db),
               'mean S/N [dB] (larger is better)', 'tab:blue', result.optimum),
              (right, analysis.mean_table, sum(analysis.mean_response) / len(analysis.mean_response),
               'mean settling time [s]', 'tab:orange', result.fastest))
    for subfigure, table, overall, label, colour, chosen in panels:
        axes = subfigure.subplots(1, len(table.factor_names), sharey=True)
        for column, (ax, name) in enumerate(zip(axes, table.factor_names)):
            means = table.level_means[column]
            levels = list(range(1, len(means) + 1))
            ax.plot(levels, means, marker='o', color=colour)
            best = chosen[column]
            ax.plot([best], [means[best - 1]], marker='o', markersize=10, fillstyle='none',
                    color='black')   # the level the optimum picks
            ax.axhline(overall, color='grey', linestyle='--', linewidth=0.8)
            ax.set_xticks(levels)
            ax.set_title(name)
            ax.set_xlabel('level')
            ax.grid(True, alpha=0.3)
        axes[0].set_ylabel(label)
        subfigure.suptitle(label.split(' (')[0].replace('mean ', 'Main effects: '))
    figure.suptitle(f'{result.config.outer} outer array x L9 inner array: '
                    f'{len(result.outer)} noise conditions per trial')
    path = Path(png_path)
    figure.savefig(path, dpi=dpi, format='png')
    return path
