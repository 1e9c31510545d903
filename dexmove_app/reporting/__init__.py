"""Reports of evaluation results: matplotlib plots (Agg backend, no display) and Markdown tables.

:mod:`.plots` holds the drawing primitives any table can use (grouped success bars with Wilson
intervals, value bars, series over a numeric x); :mod:`.eval_report` turns the per-trial records of
``dexmove eval`` into the tables and plots behind ``dexmove report``.
"""

from .eval_report import (
    DISTANCE_BINS_M,
    YAW_BINS_DEG,
    EvalTables,
    eval_tables,
    load_trials,
    markdown_table,
    render_eval_report,
    success_cell,
)
from .plots import FIGURE_FORMATS, plot_series, plot_success_bars, plot_value_bars

__all__ = ["DISTANCE_BINS_M", "FIGURE_FORMATS", "YAW_BINS_DEG", "EvalTables", "eval_tables", "load_trials",
           "markdown_table", "plot_series", "plot_success_bars", "plot_value_bars", "render_eval_report",
           "success_cell"]
