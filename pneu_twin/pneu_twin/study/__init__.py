"""The Taguchi L9 study of the cylinder sizes, ROS-free.

The design (:mod:`.l9`), the analysis (:mod:`.taguchi`, :mod:`.anova`), its results
(:mod:`.taguchi_results`), the Markdown report (:mod:`.taguchi_report`), the CSV table reader
(:mod:`.table_csv`) and the main-effects plot (:mod:`.main_effects_plot`).  Nothing here imports
ROS: ``pneu doe`` runs the trials through the graph and hands the levels and the
measured responses to :func:`analyse_taguchi`; ``pneu taguchi`` does the same from a
CSV table.

The names below are loaded on first use (PEP 562): statsmodels, scipy and pyDOE3
take about a second to import, and reading or rejecting a table needs none of them.
"""
from __future__ import annotations

from importlib import import_module
from typing import Any

_SUBMODULE_OF: dict[str, str] = {
    'L9_LEVEL_COUNT': 'l9', 'L9_PYDOE3_NAME': 'l9', 'NotOrthogonalError': 'l9',
    'find_orthogonality_violation': 'l9', 'is_orthogonal': 'l9', 'l9_design': 'l9',
    'AnovaRow': 'taguchi_results', 'AnovaTable': 'taguchi_results',
    'ResponseTable': 'taguchi_results',
    'TaguchiAnalysis': 'taguchi_results', 'TaguchiPrediction': 'taguchi_results',
    'TableError': 'table_csv', 'TaguchiTable': 'table_csv', 'read_taguchi_csv': 'table_csv',
    'paper_table_iv_path': 'table_csv',
    'analyse_taguchi': 'taguchi', 'smaller_is_better_sn_db': 'taguchi',
    'format_markdown_report': 'taguchi_report', 'plot_main_effects': 'main_effects_plot',
}

__all__ = sorted(_SUBMODULE_OF)


def __getattr__(name: str) -> Any:
    if name not in _SUBMODULE_OF:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(import_module(f'.{_SUBMODULE_OF[name]}', __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_SUBMODULE_OF))
