"""Notes on GNSS filters whose score is mostly their start: the poses before the first GNSS fix
and while the filter moves from where it started (often (0, 0)) onto the fixes.

A filter that fuses GNSS but starts before the first fix holds its initial position until that
fix, then jumps to it; the ATE counts that jump like any other error. :func:`gnss_start_notes`
says so, with the numbers, when the poses of that start carry most of the squared error. The
scores themselves are not changed.
"""

from __future__ import annotations

import numpy as np

from vinenav.evaluation.evaluate import EstimateEvaluation
from vinenav.report.experiment_data import ExperimentReportData
from vinenav.report.thesis_tables import ordered_references, reference_description

SETTLE_S = 2.0
"""Seconds after the first fix counted as the start: the time a filter takes to pull its state
onto the fixes (a choice of presentation, not measured on any run)."""

DOMINANT_SHARE = 0.5
"""The start dominates when its poses carry more than this share of the squared ATE."""


def _rmse(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2)))


def start_note(ev: EstimateEvaluation, first_fix_s: float, against: str) -> str | None:
    """The note on one evaluation, or ``None`` when its start does not dominate its error.

    Args:
        ev: the evaluation (ATE per associated pose, stamps in seconds).
        first_fix_s: stamp of the first GNSS fix the filter could fuse, seconds.
        against: the reference, in words.
    """
    stamps = ev.ref.stamps_s
    errors = ev.ate.trans_m
    if stamps is None or errors.size == 0:
        return None
    start = stamps < first_fix_s + SETTLE_S
    total = float(np.sum(errors**2))
    if not start.any() or start.all() or total <= 0.0:
        return None
    share = float(np.sum(errors[start] ** 2)) / total
    if share <= DOMINANT_SHARE:
        return None
    before = stamps < first_fix_s
    t0 = float(stamps[0])
    before_text = (
        f"{int(before.sum())} poses before the fix (ATE RMSE {_rmse(errors[before]):.3g} m)"
        if before.any()
        else "no pose before the fix"
    )
    return (
        f"{ev.name} against {against}: {100.0 * share:.0f} % of its squared ATE comes from its "
        f"start, the {int(start.sum())} poses up to {SETTLE_S:g} s after the first GNSS fix "
        f"(which came {first_fix_s - t0:.1f} s after its first scored pose; {before_text}): "
        "ATE RMSE "
        f"{_rmse(errors[start]):.3g} m (max {float(np.max(errors[start])):.3g} m) over the "
        f"start, {_rmse(errors[~start]):.3g} m over the {int((~start).sum())} poses after it. "
        "The scores include the start."
    )


def gnss_start_notes(data: ExperimentReportData) -> list[str]:
    """One note per GNSS filter and reference (primary alignment) whose error is dominated by
    its start; none without GNSS."""
    if data.gnss_first_fix_s is None:
        return []
    notes = []
    for reference in ordered_references(data.evaluations):
        evs = data.evaluations[reference].get(data.primary_alignment, {})
        for name in data.gnss_filters:
            if name in evs:
                against = reference_description(reference)
                note = start_note(evs[name], data.gnss_first_fix_s, against)
                if note is not None:
                    notes.append(note)
    return notes
