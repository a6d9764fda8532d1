"""The Taguchi L9 study of the cylinder sizes, ROS-free.

The design (:mod:`.l9`), the analysis (:mod:`.taguchi`, :mod:`.anova`), its results
(:mod:`.taguchi_results`), the Markdown report (:mod:`.taguchi_report`), the CSV table reader
(:mod:`.table_csv`) and the main-effects plot (:mod:`.main_effects_plot`).  Nothing here imports
ROS: ``pneu doe`` runs the trials through the graph and hands the levels and the
measured responses to :func:`analyse_taguchi`; ``pneu taguchi`` does the same from a
CSV table.

Import the names from their modules (``from pneu_twin.study.taguchi import
analyse_taguchi``): this package re-exports nothing, because statsmodels, scipy and
pyDOE3 take about a second to import and reading or rejecting a table needs none of
them.
"""
