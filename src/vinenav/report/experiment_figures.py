"""Figures of the experiment page: the thesis' trajectory and statistics figures, the GNSS fix
state and the VO tracking quality, as PNG files.

Trajectories are drawn in the x-y plane (top view, metres, equal aspect) with the reflective
landmarks (map frame) as circles; the true pose is black, every other trajectory keeps one
colour in every figure (by its place in the page's order, :func:`trajectory_colours`). The
box/violin panels, the ATE-over-time plot and the atomic PNG writing are those of
:mod:`vinenav.report.figures`. Time axes are seconds since the first stamp of the run. Figures
use :class:`matplotlib.figure.Figure` (no pyplot).
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from numpy.typing import NDArray

from vinenav.evaluation.evaluate import EstimateEvaluation
from vinenav.evaluation.result import reference_key
from vinenav.recording import STAGES
from vinenav.report.experiment_data import ExperimentReportData, Series
from vinenav.report.figures import (
    REFERENCE_COLOUR,
    FigureInfo,
    distribution_panels,
    draw_distribution_panel,
    estimate_colours,
    plot_ate_over_time,
    save_figure,
    top_view_axes,
)
from vinenav.report.tables import safe_stem
from vinenav.report.thesis_tables import (
    ordered_estimates,
    ordered_references,
    reference_description,
)
from vinenav.types import Trajectory

Array = NDArray[np.float64]

LANDMARK_COLOUR = "#8c510a"
LOST_COLOUR = "#d62728"
NO_MESSAGE_GAP = 5.0
"""A GNSS gap longer than this many median fix intervals is drawn as "no message"."""

FIX_STATES: dict[int, tuple[str, str]] = {
    4: ("RTK fixed", "#1a9850"),
    5: ("RTK float", "#fee08b"),
    2: ("DGPS", "#74add1"),
    1: ("single", "#f46d43"),
    0: ("no fix", "#7f7f7f"),
}
"""NMEA GGA fix quality → label and colour, best first."""


def trajectory_colours(names: Iterable[str]) -> dict[str, str]:
    """One colour per trajectory name, by its place in the page's order; ``truth`` is black."""
    ordered = ordered_estimates(n for n in names if n != STAGES.truth)
    colours = dict(zip(ordered, estimate_colours(len(ordered)), strict=True))
    colours[STAGES.truth] = REFERENCE_COLOUR
    return colours


def run_start_s(data: ExperimentReportData) -> float:
    """The first stamp of the run (s): of any reference, estimate or time series; 0 without."""
    firsts = [
        float(t.stamps_s[0])
        for t in (*data.references.values(), *data.estimates.values())
        if t.stamps_s is not None and len(t) > 0
    ]
    for series in (data.gnss_fix_quality, data.vo_inliers):
        if series is not None and series.stamps_s.size:
            firsts.append(float(series.stamps_s[0]))
    return min(firsts, default=0.0)


def _map_figure(trajectories: Iterable[Trajectory], landmarks_xy: Array) -> Figure:
    """A figure whose height follows the x-y extent of what it shows (a 9 m row is flat)."""
    points = [t.positions_xyz[:, :2] for t in trajectories] + [landmarks_xy.reshape(-1, 2)]
    span = np.ptp(np.vstack(points), axis=0) + 1.0
    height = float(np.clip(6.5 * span[1] / span[0] + 1.3, 3.2, 7.0))
    return Figure(figsize=(9.5, height), layout="constrained")


def _map_axes(fig: Figure, title: str, landmarks_xy: Array) -> Axes:
    ax = top_view_axes(fig, title)
    if landmarks_xy.size:
        ax.scatter(
            landmarks_xy[:, 0],
            landmarks_xy[:, 1],
            s=140,
            facecolors="none",
            edgecolors=LANDMARK_COLOUR,
            linewidths=2.0,
            label="landmarks (map frame)",
            zorder=6,
        )
    return ax


def _line(ax: Axes, traj: Trajectory, colour: str, label: str, *, reference: bool) -> None:
    xy = traj.positions_xyz[:, :2]
    ax.plot(
        xy[:, 0],
        xy[:, 1],
        color=colour,
        linewidth=1.8 if reference else 1.1,
        linestyle="--" if reference and colour != REFERENCE_COLOUR else "-",
        alpha=1.0 if reference else 0.85,
        label=label,
    )


def _legend(ax: Axes) -> None:
    ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize="small", frameon=False)


def plot_raw_trajectories(
    data: ExperimentReportData, colours: Mapping[str, str], path: Path
) -> Path:
    """Every reference and estimate as produced, each in its own frame, over the landmarks.

    References are drawn wider (dashed for the LiDAR ones), the true pose in black.
    """
    fig = _map_figure([*data.references.values(), *data.estimates.values()], data.landmarks_xy)
    ax = _map_axes(fig, "Trajectories as produced (each in its own frame)", data.landmarks_xy)
    for name in ordered_references(data.references):
        label = f"{name} (reference)"
        _line(ax, data.references[name], colours[name], label, reference=True)
    for name in ordered_estimates(data.estimates):
        _line(ax, data.estimates[name], colours[name], name, reference=False)
    _legend(ax)
    return save_figure(fig, path)


def plot_aligned_trajectories(
    reference: Trajectory,
    evaluations: Sequence[EstimateEvaluation],
    landmarks_xy: Array,
    colours: Mapping[str, str],
    path: Path,
) -> Path:
    """The reference and every aligned estimate in the reference frame, over the landmarks;
    circles mark the first poses."""
    fig = _map_figure([reference, *(ev.aligned for ev in evaluations)], landmarks_xy)
    title = f"Aligned to {reference.name} (reference frame)"
    ax = _map_axes(fig, title, landmarks_xy)
    ref_colour = colours.get(reference.name, REFERENCE_COLOUR)
    _line(ax, reference, ref_colour, f"{reference.name} (reference)", reference=True)
    for ev in evaluations:
        _line(ax, ev.aligned, colours[ev.name], ev.name, reference=False)
        start = ev.aligned.positions_xyz[0]
        ax.plot(start[0], start[1], "o", color=colours[ev.name], markerfacecolor="none", zorder=5)
    start = Line2D(
        [], [], color="0.3", marker="o", markerfacecolor="none", linestyle="none", label="start"
    )
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(
        handles=[*handles, start],
        loc="center left",
        bbox_to_anchor=(1.02, 0.5),
        fontsize="small",
        frameon=False,
    )
    return save_figure(fig, path)


def _runs(values: NDArray[np.int64], breaks: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``(start, stop)`` index ranges of equal consecutive values, also split after every
    index ``k`` where ``breaks[k]`` (``breaks`` has one element less than ``values``)."""
    edges = np.flatnonzero((np.diff(values) != 0) | breaks) + 1
    bounds = np.concatenate(([0], edges, [values.size]))
    return [(int(a), int(b)) for a, b in itertools.pairwise(bounds)]


NO_MESSAGE = "no message"


def _state(quality: int | None) -> tuple[str, str]:
    """Label and colour of a fix quality; ``None`` is a gap without messages."""
    if quality is None:
        return NO_MESSAGE, "white"
    return FIX_STATES.get(quality, (f"quality {quality}", "#9467bd"))


def _fix_pieces(series: Series) -> list[tuple[float, int | None, float]]:
    """``(start_s, quality, duration_s)`` of every run of one fix quality, and of every long
    gap (quality ``None``).

    Each fix holds until the next one (the last for the median interval); a gap longer than
    :data:`NO_MESSAGE_GAP` median intervals is a gap from that limit on.
    """
    stamps = np.asarray(series.stamps_s, dtype=np.float64)
    if stamps.size == 0:
        return []
    quality = np.rint(np.asarray(series.values, dtype=np.float64)).astype(np.int64)
    steps = np.diff(stamps)
    interval = float(np.median(steps)) if steps.size else 1.0
    limit = NO_MESSAGE_GAP * interval
    held = np.minimum(np.append(steps, interval), limit)
    pieces: list[tuple[float, int | None, float]] = [
        (float(stamps[a]), int(quality[a]), float(np.sum(held[a:b])))
        for a, b in _runs(quality, steps > limit)
    ]
    for k in np.flatnonzero(steps > limit):
        pieces.append((float(stamps[k]) + limit, None, float(steps[k]) - limit))
    return pieces


def fix_state_fractions(series: Series) -> dict[str, float]:
    """Share of the time (0–1) in each fix state (``RTK fixed``, ``RTK float``, ``DGPS``,
    ``single``, ``no fix``) and without messages (``no message``), best state first."""
    pieces = _fix_pieces(series)
    total = sum(duration for _, _, duration in pieces) or 1.0
    order = [*FIX_STATES, None]
    shares: dict[str, float] = {}
    for _, quality, duration in sorted(
        pieces, key=lambda p: order.index(p[1]) if p[1] in order else len(order)
    ):
        label = _state(quality)[0]
        shares[label] = shares.get(label, 0.0) + duration / total
    return shares


def plot_fix_timeline(series: Series, t0_s: float, path: Path) -> Path:
    """The GNSS fix state over time as a colour band; the legend gives each state's share."""
    fig = Figure(figsize=(9.5, 2.0), layout="constrained")
    ax = fig.add_subplot()
    colours: dict[str, str] = {}
    pieces = _fix_pieces(series)
    for start, quality, duration in pieces:
        label, colour = _state(quality)
        colours[label] = colour
        hatch = "//" if quality is None else None
        ax.broken_barh(
            [(start - t0_s, duration)], (0.0, 1.0), facecolors=colour, edgecolor="none", hatch=hatch
        )
    handles = [
        Patch(
            facecolor=colours[label],
            hatch="//" if label == NO_MESSAGE else None,
            edgecolor="0.4",
            label=f"{label} ({100.0 * share:.1f} %)",
        )
        for label, share in fix_state_fractions(series).items()
    ]
    fig.legend(handles=handles, loc="outside upper center", ncols=min(len(handles), 6))
    ax.set_yticks([])
    ax.set_xlabel("time since start of run (s)")
    end = max(start + duration for start, _, duration in pieces)
    ax.set_xlim(float(series.stamps_s[0]) - t0_s, end - t0_s)
    return save_figure(fig, path)


def plot_vo_inliers(series: Series, lost_stamps_s: Array, t0_s: float, path: Path) -> Path:
    """PnP inliers per frame over time; frames where tracking was lost marked in red."""
    fig = Figure(figsize=(9.5, 3.2), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(series.stamps_s - t0_s, series.values, color="#1f77b4", linewidth=1.0, label="inliers")
    if lost_stamps_s.size:
        ax.vlines(
            lost_stamps_s - t0_s,
            0.0,
            1.0,
            transform=ax.get_xaxis_transform(),
            colors=LOST_COLOUR,
            alpha=0.5,
            linewidth=1.0,
            label=f"lost frames ({lost_stamps_s.size})",
        )
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time since start of run (s)")
    ax.set_ylabel("PnP inliers")
    ax.set_title("Visual odometry: inliers per frame", fontsize="medium")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize="small")
    return save_figure(fig, path)


def plot_statistics(evaluations: Sequence[EstimateEvaluation], path: Path) -> Path:
    """Box (left) and violin (right) plots of the translation ATE and of the RE at each length
    (increasing), all estimates side by side; the RPE is left out, as in the thesis.

    The panels are those of :func:`vinenav.report.figures.plot_distributions`, on a wider
    figure with slanted labels so that eight estimates stay legible.
    """
    panels = distribution_panels([dataclasses.replace(ev, rpe={}) for ev in evaluations])
    names = [ev.name for ev in evaluations]
    width = 10.0 if len(names) <= 5 else 12.0
    fig = Figure(figsize=(width, 1.0 + 3.0 * len(panels)), layout="constrained")
    axes = fig.subplots(len(panels), 2, squeeze=False, sharey="row")
    for row, panel in zip(axes, panels, strict=True):
        draw_distribution_panel(row[0], row[1], panel, names)
        for ax in row:
            for label in ax.get_xticklabels():
                label.set_rotation(35.0)
                label.set_horizontalalignment("right")
                label.set_rotation_mode("anchor")
    colours = estimate_colours(len(names))
    handles = [Patch(facecolor=c, alpha=0.6, label=n) for c, n in zip(colours, names, strict=True)]
    fig.legend(handles=handles, loc="outside upper center", ncols=min(len(handles), 8))
    return save_figure(fig, path)


def _reference_trajectory(
    data: ExperimentReportData, reference: str, evaluations: Sequence[EstimateEvaluation]
) -> Trajectory:
    if reference in data.references:
        return data.references[reference]
    return max((ev.ref for ev in evaluations), key=len)


def _raw_caption(data: ExperimentReportData) -> str:
    """The caption of the raw trajectories: only what the run has (references, landmarks)."""
    kinds = []
    if STAGES.truth in data.references:
        kinds.append("the true pose in black")
    others = [name for name in data.references if name != STAGES.truth]
    if others:
        kinds.append(f"{', '.join(others)} dashed")
    references = (
        f"References (wide lines; {', '.join(kinds)})" if kinds else "References (wide lines)"
    )
    what = f"{references} and estimates" if data.references else "Estimates"
    over = ", over the reflective landmarks (circles, map frame)" if data.landmarks_xy.size else ""
    return f"{what}, each in its own frame before alignment{over}; x-y top view, metres."


def write_thesis_figures(
    out_dir: Path, data: ExperimentReportData, colours: Mapping[str, str]
) -> list[FigureInfo]:
    """Replicas of the thesis' Figs. 57–62 for every reference of the primary alignment:
    raw trajectories, aligned trajectories, ATE/RE box and violin plots, ATE over time."""
    align = data.primary_alignment
    landmarks = data.landmarks_xy.size > 0
    figures: list[FigureInfo] = []
    if data.references or data.estimates:
        plot_raw_trajectories(data, colours, out_dir / "exp_trajectories_raw.png")
        figures.append(
            FigureInfo(
                "exp_trajectories_raw.png",
                "Trajectories as produced",
                _raw_caption(data),
            )
        )
    per_reference: dict[str, list[EstimateEvaluation]] = {}
    for reference in ordered_references(data.evaluations):
        evs = data.evaluations[reference].get(align, {})
        if evs:
            per_reference[reference] = [evs[n] for n in ordered_estimates(evs)]
    later: list[FigureInfo] = []
    for reference, evaluations in per_reference.items():
        stem, label = safe_stem(reference), reference_key(reference)
        against = reference_description(reference)
        ref_traj = _reference_trajectory(data, reference, evaluations)
        aligned = f"exp_aligned_{stem}.png"
        plot_aligned_trajectories(
            ref_traj, evaluations, data.landmarks_xy, colours, out_dir / aligned
        )
        figures.append(
            FigureInfo(
                aligned,
                f"Aligned trajectories, {label}",
                f"Estimates aligned ({align}) to {against} in its frame"
                + (", over the landmarks (large circles, map frame)" if landmarks else "")
                + "; small open circles mark the first poses; metres.",
            )
        )
        stats = f"exp_statistics_{stem}.png"
        plot_statistics(evaluations, out_dir / stats)
        later.append(
            FigureInfo(
                stats,
                f"ATE and RE statistics, {label}",
                f"Box plots (left; whiskers at 1.5 IQR) and violin plots (right) of the "
                f"translation ATE and of the RE at each sub-trajectory length, {align} alignment "
                f"to {against}, metres.",
            )
        )
    for reference, evaluations in per_reference.items():
        stem, label = safe_stem(reference), reference_key(reference)
        ate_time = f"exp_ate_time_{stem}.png"
        plot_ate_over_time(evaluations, out_dir / ate_time)
        later.append(
            FigureInfo(
                ate_time,
                f"ATE over time, {label}",
                f"Translation ATE of every associated pose against "
                f"{reference_description(reference)} ({align} alignment) over time since the "
                "first associated stamp, metres.",
            )
        )
    return figures + later


def references_evaluated(data: ExperimentReportData) -> list[str]:
    """References with evaluations of the primary alignment, in page order."""
    return [
        r
        for r in ordered_references(data.evaluations)
        if data.evaluations[r].get(data.primary_alignment)
    ]


def known_trajectory_names(data: ExperimentReportData) -> list[str]:
    """Every trajectory name the page colours: references, estimates and evaluated names."""
    names = {*data.references, *data.estimates}
    for by_alignment in data.evaluations.values():
        for evs in by_alignment.values():
            names.update(evs)
    return sorted(names)
