"""Main-effects plot of a Taguchi analysis (the paper's Fig. 4) as a PNG.

matplotlib is imported inside the function, so importing the study package (and
``pneu taguchi`` without ``--plot``) does not pay for it.  The figure is drawn on an
Agg canvas of its own, never through pyplot, so it neither needs a display nor
changes the backend of a process that also uses pyplot.
"""
from __future__ import annotations

from pathlib import Path

from .taguchi_results import ResponseTable, TaguchiAnalysis


# room for the y label and tick labels (left), the x labels (bottom), the title and
# the axes' titles (top) [in]
MARGINS_IN = {'left': 0.75, 'right': 0.1, 'bottom': 0.5, 'top': 0.75}


def _draw_row(axes_row, table: ResponseTable, overall: float, ylabel: str) -> None:
    for column, (axes, name) in enumerate(zip(axes_row, table.factor_names)):
        means = table.level_means[column]
        levels = list(range(1, len(means) + 1))
        axes.plot(levels, means, marker='o', color='tab:blue')
        # Minitab draws the grand mean dashed: a level above or below it is the effect.
        axes.axhline(overall, color='grey', linestyle='--', linewidth=0.8)
        axes.set_xticks(levels)
        axes.set_title(name)
        axes.set_xlabel('level')
        axes.grid(True, alpha=0.3)
        if column == 0:
            axes.set_ylabel(ylabel)


def plot_main_effects(analysis: TaguchiAnalysis, png_path: str | Path,
                      include_sn: bool = True, dpi: int = 120) -> Path:
    """Write the main-effects plot: mean response per level of each factor, and mean S/N.

    :param analysis: the result of :func:`~.taguchi.analyse_taguchi`.
    :param png_path: file to write (PNG); its folder must exist.
    :param include_sn: add a second row with the mean S/N ratio [dB] per level.
    :param dpi: resolution [dots per inch].
    :returns: the path written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    factor_count = len(analysis.factor_names)
    row_count = 2 if include_sn else 1
    width_in, height_in = 2.6 * factor_count, 2.6 * row_count + 0.6
    figure = Figure(figsize=(width_in, height_in))
    FigureCanvasAgg(figure)
    axes = figure.subplots(row_count, factor_count, sharey='row', squeeze=False)
    # Fixed margins [in], not constrained layout: its measuring pass over every tick
    # and label took half of the plot's ~2 s (at the end of `pneu doe`, after the trials)
    figure.subplots_adjust(left=MARGINS_IN['left'] / width_in,
                           right=1.0 - MARGINS_IN['right'] / width_in,
                           bottom=MARGINS_IN['bottom'] / height_in,
                           top=1.0 - MARGINS_IN['top'] / height_in,
                           wspace=0.08, hspace=0.45)
    overall_mean = sum(analysis.mean_response) / len(analysis.mean_response)
    _draw_row(axes[0], analysis.mean_table, overall_mean,
              f'mean {analysis.response_name} [{analysis.response_unit}]')
    if include_sn:
        overall_sn = sum(analysis.sn_db) / len(analysis.sn_db)
        _draw_row(axes[1], analysis.sn_table, overall_sn, 'mean S/N [dB]')
    figure.suptitle(f'Main effects for {analysis.response_name} (smaller is better)')
    path = Path(png_path)
    figure.savefig(path, dpi=dpi, format='png')
    return path
