"""The experiment page: ``index.html`` with the thesis' tables and figures replicated for a run.

:func:`write_experiment_report` writes the figures (:mod:`vinenav.report.experiment_figures`)
and then the page, every file atomically; the page is static (inline CSS, no scripts, no web
fonts) and links its images by relative name, so the folder opens from disk and can be moved.
It shows, in order: the run (title, description, stage timings, notes), Table 2 (ATE) and
Table 3 (RE) against each reference beside the thesis' numbers, the thesis' figures, the GNSS
fix state, the VO tracking, the filters' counters, the other alignments and the conclusion.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.evaluation.evaluate import EstimateEvaluation
from vinenav.evaluation.result import reference_key
from vinenav.evaluation.stats import Statistics
from vinenav.output_files import write_bytes
from vinenav.recording import STAGES
from vinenav.report.conclusion import conclusion_sentences
from vinenav.report.experiment_data import ExperimentReportData
from vinenav.report.experiment_figures import (
    fix_state_fractions,
    known_trajectory_names,
    plot_fix_timeline,
    plot_vo_inliers,
    references_evaluated,
    run_start_s,
    trajectory_colours,
    write_thesis_figures,
)
from vinenav.report.figures import FigureInfo
from vinenav.report.gnss_start import gnss_start_notes
from vinenav.report.html import template_environment
from vinenav.report.tables import sorted_labels
from vinenav.report.thesis_tables import (
    STAT_COLUMNS,
    THESIS_NOTE,
    RowGroup,
    ordered_estimates,
    ordered_references,
    reference_description,
    thesis_group,
    vinenav_groups,
)

TEMPLATE = "experiment.html.j2"
INDEX = "index.html"
GNSS_PNG = "exp_gnss_fix.png"
VO_PNG = "exp_vo_inliers.png"
COUNTER_ORDER = ("fused", "rejected", "skipped")
DATA_SUFFIXES = (".json", ".tum", ".csv")


@dataclass(frozen=True)
class _Table:
    """One replicated table: vinenav's groups, then the thesis' rows (``None`` when absent)."""

    id: str
    heading: str
    groups: list[RowGroup]
    thesis: RowGroup | None
    missing_notes: dict[str, dict[str, str]]


@dataclass(frozen=True)
class _Counts:
    """The filters' counters: one row per filter and sensor, one column per counter."""

    columns: list[str]
    rows: list[tuple[str, str, list[str | None]]]


@dataclass(frozen=True)
class _AlignmentTable:
    """ATE RMSE (m) by estimate, for each ``(reference, alignment)`` column."""

    columns: list[tuple[str, str]]
    rows: list[tuple[str, list[float | None]]]

    @property
    def spans(self) -> list[tuple[str, int]]:
        """Each reference and how many alignment columns it has, in column order."""
        groups = itertools.groupby(self.columns, key=_first)
        return [(reference_key(ref), len(list(cols))) for ref, cols in groups]


def _first(column: tuple[str, str]) -> str:
    return column[0]


def _primary(data: ExperimentReportData) -> dict[str, dict[str, EstimateEvaluation]]:
    """``{reference: {estimate: evaluation}}`` of the primary alignment."""
    return {r: dict(data.evaluations[r].get(data.primary_alignment, {})) for r in data.evaluations}


def _missing_notes(
    primary: Mapping[str, Mapping[str, EstimateEvaluation]], groups: list[RowGroup], length: str
) -> dict[str, dict[str, str]]:
    """Why an estimate has no RE at ``length``: its evaluation's note, by group and estimate."""
    notes: dict[str, dict[str, str]] = {}
    prefix = f"RE length {length} m"
    for group in groups:
        for name in group.missing:
            ev = primary[group.reference][name]
            found = next((n for n in ev.notes if n.startswith(prefix)), "not computed")
            notes.setdefault(group.key, {})[name] = found
    return notes


def _tables(data: ExperimentReportData) -> tuple[_Table, list[_Table]]:
    """Table 2 (ATE) and one Table 3 (RE) per length, in increasing order."""
    primary = _primary(data)
    thesis = data.thesis_tables
    ate_groups = vinenav_groups(primary, "ate", with_thesis=thesis)
    ate = _Table(
        "table2",
        "Table 2 — ATE (absolute trajectory error, translation, m)",
        ate_groups,
        thesis_group("ate") if thesis else None,
        {},
    )
    lengths = sorted_labels(k for evs in primary.values() for ev in evs.values() for k in ev.re)
    re_tables = []
    for length in lengths:
        groups = vinenav_groups(primary, "re", length, with_thesis=thesis)
        re_tables.append(
            _Table(
                f"table3-{length}",
                f"Table 3 — RE over {length} m sub-trajectories (translation, m)",
                groups,
                thesis_group("re", length) if thesis else None,
                _missing_notes(primary, groups, length),
            )
        )
    return ate, re_tables


def _count_cell(value: float | None) -> str | None:
    """Counters as integers, diagnostics (NIS) with two decimals."""
    if value is None:
        return None
    return str(int(value)) if float(value).is_integer() else f"{value:.2f}"


def _counts(data: ExperimentReportData) -> _Counts:
    present = {
        key for sensors in data.filter_counts.values() for c in sensors.values() for key in c
    }
    columns = [c for c in COUNTER_ORDER if c in present] + sorted(present.difference(COUNTER_ORDER))
    rows = [
        (filt, sensor, [_count_cell(counts.get(c)) for c in columns])
        for filt in ordered_estimates(data.filter_counts)
        for sensor, counts in sorted(data.filter_counts[filt].items())
    ]
    return _Counts(columns, rows)


def _alignment_table(data: ExperimentReportData) -> _AlignmentTable | None:
    """ATE RMSE per estimate for the primary and every other alignment; ``None`` when only the
    primary one was computed."""
    columns = [
        (reference, align)
        for reference in ordered_references(data.evaluations)
        for align in [data.primary_alignment, *sorted(data.evaluations[reference])]
        if data.evaluations[reference].get(align)
    ]
    columns = list(dict.fromkeys(columns))
    if all(align == data.primary_alignment for _, align in columns):
        return None
    names = ordered_estimates(n for r, a in columns for n in data.evaluations[r][a])
    rows = []
    for name in names:
        values: list[float | None] = []
        for reference, align in columns:
            ev = data.evaluations[reference][align].get(name)
            values.append(None if ev is None else Statistics.of(ev.ate.trans_m).rmse)
        rows.append((name, values))
    return _AlignmentTable(columns, rows)


def _gnss(data: ExperimentReportData, out_dir: Path, t0_s: float) -> dict[str, Any] | None:
    series = data.gnss_fix_quality
    if series is None or series.stamps_s.size == 0:
        return None
    plot_fix_timeline(series, t0_s, out_dir / GNSS_PNG)
    figure = FigureInfo(
        GNSS_PNG,
        "GNSS fix state",
        "Fix quality of every GNSS message over time (NMEA GGA quality: RTK fixed, RTK float, "
        "DGPS, single, no fix); each fix holds until the next, hatched spans had no message. "
        "The legend gives each state's share of the time.",
    )
    return {"figure": figure, "shares": fix_state_fractions(series), "n": series.stamps_s.size}


def _vo(data: ExperimentReportData, out_dir: Path, t0_s: float) -> dict[str, Any] | None:
    series = data.vo_inliers
    if series is None or series.stamps_s.size == 0:
        return None
    lost = np.asarray(data.vo_lost_stamps_s, dtype=np.float64)
    plot_vo_inliers(series, lost, t0_s, out_dir / VO_PNG)
    figure = FigureInfo(
        VO_PNG,
        "Visual odometry tracking",
        "PnP RANSAC inliers of every camera frame over time (0 when lost); red lines mark the "
        "frames where tracking was lost.",
    )
    return {
        "figure": figure,
        "frames": int(series.stamps_s.size),
        "lost": int(lost.size),
        "median_inliers": float(np.median(series.values)),
    }


def _data_files(out_dir: Path) -> list[str]:
    """Names of the data files beside the page (``summary.json``, ``*.tum``, CSVs)."""
    return sorted(
        p.name for p in out_dir.iterdir() if p.is_file() and p.suffix.lower() in DATA_SUFFIXES
    )


REFERENCE_BANNERS = {
    "none": "No ground truth. This recording has no true pose, no GNSS and no reference file, "
    "so nothing on this page measures accuracy: the tables give the differences between the "
    "estimates and one filter (not errors) and each sensor's innovation consistency (NIS), "
    "the figures the trajectories.",
    "gnss": "Weak reference: every GNSS fix of the recording (no true pose, no RTK fixed "
    "solution). Its own error (metres for a single fix) is in every number, and the filters "
    "that fuse GNSS are scored against their own input.",
    "rtk_gnss": "Reference: the recording's RTK-fixed GNSS fixes (centimetre level), not a true "
    "pose; filters that fuse GNSS are scored against their own input.",
    "file": "Reference: the trajectory file given with --reference.",
}
"""What the page says about its reference, by kind (nothing for the simulator's truth)."""


def association_words(t_max_diff_s: float | None) -> str:
    """How poses were paired, for the tables' captions."""
    if t_max_diff_s is None:
        return "paired by nearest stamp"
    return f"paired by nearest stamp within t_max_diff_s = {t_max_diff_s:g} s"


def _reference_words(data: ExperimentReportData, reference: str) -> str:
    """A reference in words, with the path of a reference file."""
    named = reference in ("file", data.reference_name)
    if data.reference == "file" and named and data.reference_file is not None:
        return f"the reference file {data.reference_file}"
    return reference_description(reference)


def _banner(data: ExperimentReportData) -> str:
    """What the page says first about its reference (nothing for the simulator's truth)."""
    banner = REFERENCE_BANNERS.get(data.reference, "")
    if data.reference == "file" and data.reference_file is not None:
        return f"{banner[:-1]}: {data.reference_file}."
    return banner


def no_truth_note(data: ExperimentReportData, evaluated: list[str]) -> str:
    """What the estimates are compared with when the run has no true pose: every reference
    evaluated, in words (a filter's output, when there is no ground truth at all)."""
    if not evaluated:
        return "This run has no true pose (truth), and no estimate was compared with anything."
    if data.reference == "none":
        base = ", ".join(evaluated)
        return (
            f"This run has no ground truth: the estimates are compared with {base}, another "
            "estimate (differences, not errors)."
        )
    words = [_reference_words(data, r) for r in evaluated]
    listed = words[0] if len(words) == 1 else f"{', '.join(words[:-1])} and {words[-1]}"
    return f"This run has no true pose (truth): the estimates are compared with {listed}."


def write_experiment_report(out_dir: Path, data: ExperimentReportData) -> Path:
    """Write the experiment page ``out_dir/index.html`` and its PNG figures, atomically.

    The page is written last, so it never links a figure that is not there yet. Tables show
    translation errors in metres with 6 decimals, for ``data.primary_alignment``; the thesis'
    own numbers appear beside them when ``data.thesis_tables`` is set.

    Args:
        out_dir: the report folder (created if missing); files of the same names are replaced.
        data: everything the experiment measured.

    Returns:
        The path of ``index.html``.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    colours = trajectory_colours(known_trajectory_names(data))
    t0_s = run_start_s(data)
    figures = write_thesis_figures(out_dir, data, colours)
    table2, table3 = _tables(data)
    evaluated = references_evaluated(data)
    context: dict[str, Any] = {
        "title": data.title,
        "description": data.description,
        "stages": list(data.stage_seconds.items()),
        "total_seconds": float(sum(data.stage_seconds.values())),
        "notes": list(data.notes),
        "primary_alignment": data.primary_alignment,
        "group_descriptions": {reference_key(r): _reference_words(data, r) for r in evaluated},
        "has_truth": STAGES.truth in evaluated,
        "no_truth_note": no_truth_note(data, evaluated),
        "association": association_words(data.t_max_diff_s),
        "start_notes": gnss_start_notes(data),
        "table2": table2,
        "table3": table3,
        "stat_columns": STAT_COLUMNS,
        "thesis_note": THESIS_NOTE,
        "colours": colours,
        "figures": figures,
        "gnss": _gnss(data, out_dir, t0_s),
        "vo": _vo(data, out_dir, t0_s),
        "counts": _counts(data),
        "alignments": _alignment_table(data),
        "conclusion": conclusion_sentences(data),
        "reference": data.reference,
        "reference_banner": _banner(data),
        "plan_lines": list(data.plan_lines),
        "data_files": _data_files(out_dir),
    }
    html = template_environment().get_template(TEMPLATE).render(context)
    return write_bytes(out_dir / INDEX, html.encode("utf-8"))
