"""Evaluation reports: error CSVs, PNG figures and a static HTML page in one folder.

Typical use, after :func:`vinenav.evaluation.evaluate.evaluate` of each estimate::

    write_error_csvs(evaluations, out_dir)
    figures = write_figures(ref, estimates, evaluations, out_dir)
    write_report(out_dir, evaluations, figures, title=..., ref_name=ref.name, options=options)

Every file is written atomically. Only :mod:`vinenav.types`, :mod:`vinenav.evaluation`,
:mod:`vinenav.errors` and :mod:`vinenav.geometry` are used from the rest of the package.
"""

from vinenav.report.figures import (
    FigureInfo,
    estimate_colours,
    plot_aligned,
    plot_ate_over_distance,
    plot_ate_over_time,
    plot_distributions,
    plot_raw,
    write_figures,
)
from vinenav.report.html import write_report
from vinenav.report.tables import (
    CsvFile,
    StatsRow,
    csv_files,
    safe_stem,
    stats_rows,
    write_error_csvs,
)

__all__ = [
    "CsvFile",
    "FigureInfo",
    "StatsRow",
    "csv_files",
    "estimate_colours",
    "plot_aligned",
    "plot_ate_over_distance",
    "plot_ate_over_time",
    "plot_distributions",
    "plot_raw",
    "safe_stem",
    "stats_rows",
    "write_error_csvs",
    "write_figures",
    "write_report",
]
