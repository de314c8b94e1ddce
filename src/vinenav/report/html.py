"""The report page: one static ``index.html`` beside its figures and CSV files.

The page has no external resources (inline CSS, no scripts or web fonts) and refers to its files
by relative name, so the folder can be opened from disk, zipped or moved as a whole.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2
import numpy as np

from vinenav.evaluation.evaluate import EstimateEvaluation, EvaluationOptions, delta_label
from vinenav.output_files import write_bytes
from vinenav.report.figures import FigureInfo, estimate_colours
from vinenav.report.tables import (
    UNIT_NAMES,
    CsvFile,
    Metric,
    StatsRow,
    csv_files,
    stats_rows,
)

TEMPLATE = "index.html.j2"
INDEX = "index.html"


@dataclass(frozen=True)
class _Table:
    """One statistics table of the page: ``id`` names it in the HTML (``table-<id>``),
    ``missing`` holds the positions of the estimates without this series."""

    id: str
    metric: Metric
    heading: str
    rows: list[StatsRow]
    missing: list[int]


@dataclass(frozen=True)
class _Estimate:
    """What the page says about one estimate besides its errors."""

    name: str
    colour: str
    n: int
    scale: float
    yaw_deg: float
    translation_m: tuple[float, float, float]
    notes: list[str]
    csvs: list[CsvFile]


@functools.cache
def template_environment() -> jinja2.Environment:
    """The jinja2 environment of the report templates (autoescaped, strict, ``fixed`` filter)."""
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("vinenav.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters["fixed"] = lambda value, digits=6: f"{float(value):.{digits}f}"
    return env


def _render(context: dict[str, Any]) -> str:
    """The page's HTML for ``context`` (see :func:`write_report`)."""
    return template_environment().get_template(TEMPLATE).render(context)


def _settings(options: EvaluationOptions, ref_name: str) -> list[tuple[str, str]]:
    """Label and value of each evaluation setting, with units."""
    aligned_on = "all poses" if options.n_to_align is None else f"first {options.n_to_align} poses"
    unit = UNIT_NAMES[options.rpe_unit]
    pairs = "all pairs" if options.all_pairs else "consecutive pairs"
    pairs_on = "reference" if options.pairs_from_reference else "estimate"
    return [
        ("Reference", ref_name),
        ("Alignment", f"{options.align.value} (fitted on {aligned_on})"),
        (
            "Association",
            f"{options.association.value}, t_max_diff {options.t_max_diff:g} s, "
            f"estimate time offset {options.t_offset_s:g} s",
        ),
        (
            "RPE deltas",
            f"{', '.join(delta_label(d) for d in options.rpe_deltas)} {unit} "
            f"({pairs} chosen on the {pairs_on}, tolerance {options.rel_tol:g})",
        ),
        ("RE lengths", f"{', '.join(delta_label(v) for v in options.re_lengths_m)} m"),
    ]


def _estimates(evaluations: Sequence[EstimateEvaluation], out_dir: Path) -> list[_Estimate]:
    """Per estimate: alignment, notes and the CSV files present in ``out_dir``."""
    colours = estimate_colours(len(evaluations))
    plans = csv_files(evaluations)
    return [
        _Estimate(
            name=ev.name,
            colour=colour,
            n=len(ev.ref),
            scale=ev.alignment.scale,
            yaw_deg=float(np.rad2deg(ev.alignment.yaw_rad)),
            translation_m=(
                float(ev.alignment.translation[0]),
                float(ev.alignment.translation[1]),
                float(ev.alignment.translation[2]),
            ),
            notes=list(ev.notes),
            csvs=[f for f in plan if (out_dir / f.filename).is_file()],
        )
        for ev, colour, plan in zip(evaluations, colours, plans, strict=True)
    ]


def _tables(evaluations: Sequence[EstimateEvaluation], unit: str) -> list[_Table]:
    """The ATE table, then one table per RPE delta and per RE length, in increasing order."""
    tables: list[_Table] = []
    for table_id, group in itertools.groupby(stats_rows(evaluations), key=_table_id):
        rows = list(group)
        present = {r.index for r in rows}
        missing = [k for k in range(len(evaluations)) if k not in present]
        tables.append(_Table(table_id, rows[0].metric, _heading(rows[0], unit), rows, missing))
    return tables


def _table_id(row: StatsRow) -> str:
    return row.metric if not row.key else f"{row.metric}-{row.key}"


def _heading(row: StatsRow, unit: str) -> str:
    if row.metric == "ate":
        return "Absolute trajectory error (ATE)"
    if row.metric == "rpe":
        return f"Relative pose error (RPE), Δ = {row.key} {unit}"
    return f"Relative error over {row.key} m sub-trajectories (RE)"


def write_report(
    out_dir: Path,
    evaluations: Sequence[EstimateEvaluation],
    figures: Sequence[FigureInfo],
    *,
    title: str,
    ref_name: str,
    options: EvaluationOptions,
    command: str | None = None,
) -> Path:
    """Render the report page to ``out_dir/index.html`` (atomically).

    Call it after :func:`~vinenav.report.tables.write_error_csvs` and
    :func:`~vinenav.report.figures.write_figures`: the page links the CSV files found in
    ``out_dir`` and shows ``figures`` by their file names.

    Args:
        out_dir: the report folder (created if missing).
        evaluations: the evaluated estimates, in the order of the figures' colours.
        figures: the figures to show, in order.
        title: the page title.
        ref_name: the reference's name.
        options: the evaluation settings used.
        command: the command line that produced the report, shown verbatim when given.

    Returns:
        The path of ``index.html``.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    estimates = _estimates(evaluations, out_dir)
    context: dict[str, Any] = {
        "title": title,
        "ref_name": ref_name,
        "command": command,
        "settings": _settings(options, ref_name),
        "estimates": estimates,
        "tables": _tables(evaluations, UNIT_NAMES[options.rpe_unit]),
        "figures": list(figures),
    }
    return write_bytes(out_dir / INDEX, _render(context).encode("utf-8"))
