"""Figures of a report: trajectories (raw and aligned) and the error series, as PNG files.

Figures are built on :class:`matplotlib.figure.Figure` directly (no pyplot): no global figure
registry and no backend switch, so nothing to close and safe to call from worker threads. Each
estimate keeps one colour (:func:`estimate_colours`, by position in the input) in every figure;
the reference is black. Positions are plotted in the x-y plane (top view), metres.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import Collection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from numpy.typing import NDArray

from vinenav.evaluation.evaluate import EstimateEvaluation
from vinenav.evaluation.stats import Statistics
from vinenav.output_files import write_bytes
from vinenav.report.tables import UNIT_NAMES, sorted_labels
from vinenav.types import Trajectory

Array = NDArray[np.float64]

DPI = 110
REFERENCE_COLOUR = "#000000"
# Matplotlib's "tab10" without its grey, which is too close to the black reference.
PALETTE = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#bcbd22",
    "#17becf",
)

RAW_PNG = "trajectories_raw.png"
ALIGNED_PNG = "trajectories_aligned.png"
ATE_TIME_PNG = "ate_over_time.png"
ATE_DISTANCE_PNG = "ate_over_distance.png"
DISTRIBUTIONS_PNG = "error_distributions.png"


@dataclass(frozen=True)
class FigureInfo:
    """A written figure.

    Attributes:
        filename: PNG file name inside the report folder.
        title: a short heading.
        caption: what is shown, with frames and units.
    """

    filename: str
    title: str
    caption: str


def estimate_colours(n: int) -> list[str]:
    """The colours (hex) of ``n`` estimates, by position; they repeat after nine estimates."""
    return [PALETTE[k % len(PALETTE)] for k in range(n)]


def save_figure(fig: Figure, path: Path) -> Path:
    """Render ``fig`` as PNG and write it atomically to ``path``."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    return write_bytes(path, buffer.getvalue())


def top_view_axes(fig: Figure, title: str) -> Axes:
    """A new x-y axes of ``fig`` in metres, equal aspect, with a light grid."""
    ax = fig.add_subplot()
    ax.set_title(title)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    return ax


def _plot_xy(ax: Axes, traj: Trajectory, colour: str, label: str, *, mark_start: bool) -> None:
    """One trajectory's x-y line; the reference is a little wider and opaque, under the rest."""
    xy = traj.positions_xyz[:, :2]
    is_ref = colour == REFERENCE_COLOUR
    ax.plot(
        xy[:, 0],
        xy[:, 1],
        color=colour,
        linewidth=1.4 if is_ref else 1.0,
        alpha=1.0 if is_ref else 0.85,
        label=label,
    )
    if mark_start:
        ax.plot(
            xy[0, 0],
            xy[0, 1],
            "o",
            color=colour,
            markersize=12 if is_ref else 8,  # concentric when estimates start on the reference
            markeredgewidth=2.0,
            markerfacecolor="none",
            zorder=5,
        )


def plot_raw(ref_raw: Trajectory, ests_raw: Sequence[Trajectory], path: Path) -> Path:
    """Reference and estimates as given, each in its own frame, x-y top view (equal aspect).

    Args:
        ref_raw: the reference trajectory (drawn in black).
        ests_raw: the estimates, in the order of the evaluations (for the colours).
        path: the PNG to write.

    Returns:
        ``path``.
    """
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax = top_view_axes(fig, "Trajectories as given (each in its own frame)")
    _plot_xy(ax, ref_raw, REFERENCE_COLOUR, f"{ref_raw.name} (reference)", mark_start=False)
    for traj, colour in zip(ests_raw, estimate_colours(len(ests_raw)), strict=True):
        _plot_xy(ax, traj, colour, traj.name, mark_start=False)
    ax.legend(loc="best", fontsize="small")
    return save_figure(fig, path)


def _longest_reference(evaluations: Sequence[EstimateEvaluation]) -> Trajectory:
    return max((ev.ref for ev in evaluations), key=len)


def plot_aligned(
    evaluations: Sequence[EstimateEvaluation], path: Path, *, ref: Trajectory | None = None
) -> Path:
    """Reference and every aligned estimate in the reference frame, x-y top view, start marked.

    Args:
        evaluations: the evaluated estimates (their ``aligned`` poses are drawn).
        path: the PNG to write.
        ref: the reference to draw; by default the longest associated reference of
            ``evaluations``.

    Returns:
        ``path``.
    """
    reference = _longest_reference(evaluations) if ref is None else ref
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax = top_view_axes(fig, "Aligned estimates in the reference frame")
    _plot_xy(ax, reference, REFERENCE_COLOUR, f"{reference.name} (reference)", mark_start=True)
    for ev, colour in zip(evaluations, estimate_colours(len(evaluations)), strict=True):
        _plot_xy(ax, ev.aligned, colour, ev.name, mark_start=True)
    handles, _ = ax.get_legend_handles_labels()
    start = Line2D(
        [], [], color="0.3", marker="o", markerfacecolor="none", linestyle="none", label="start"
    )
    ax.legend(handles=[*handles, start], loc="best", fontsize="small")
    return save_figure(fig, path)


def _time_axis(evaluations: Sequence[EstimateEvaluation]) -> tuple[str, list[Array]]:
    """The x label and values of ATE over time: seconds since the earliest associated stamp,
    or the pose index when any estimate lacks stamps (one axis for all)."""
    stamps = [ev.ate.stamps_s for ev in evaluations if ev.ate.stamps_s is not None]
    if len(stamps) < len(evaluations):
        return "pose index", [
            np.arange(ev.ate.trans_m.size, dtype=np.float64) for ev in evaluations
        ]
    t0 = min(float(s[0]) for s in stamps)
    return "time since first stamp (s)", [s - t0 for s in stamps]


def _plot_ate_series(
    evaluations: Sequence[EstimateEvaluation], xs: Sequence[Array], xlabel: str, title: str
) -> Figure:
    """Translation ATE (m) of each estimate against ``xs``, RMSE in the legend."""
    fig = Figure(figsize=(9.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    for ev, x, colour in zip(evaluations, xs, estimate_colours(len(evaluations)), strict=True):
        rmse = Statistics.of(ev.ate.trans_m).rmse
        ax.plot(
            x, ev.ate.trans_m, color=colour, linewidth=1.0, label=f"{ev.name} (RMSE {rmse:.4f} m)"
        )
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("ATE translation (m)")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize="small")
    return fig


def plot_ate_over_time(evaluations: Sequence[EstimateEvaluation], path: Path) -> Path:
    """Per-pose translation ATE against time since the first stamp (or pose index).

    Args:
        evaluations: the evaluated estimates; without stamps on any of them, all are drawn
            against the pose index.
        path: the PNG to write.

    Returns:
        ``path``.
    """
    xlabel, xs = _time_axis(evaluations)
    fig = _plot_ate_series(evaluations, xs, xlabel, "Absolute trajectory error over time")
    return save_figure(fig, path)


def plot_ate_over_distance(evaluations: Sequence[EstimateEvaluation], path: Path) -> Path:
    """Per-pose translation ATE against distance travelled along the associated reference.

    Args:
        evaluations: the evaluated estimates.
        path: the PNG to write.

    Returns:
        ``path``.
    """
    xs = [ev.ate.distances_m for ev in evaluations]
    fig = _plot_ate_series(
        evaluations, xs, "distance along reference (m)", "Absolute trajectory error over distance"
    )
    return save_figure(fig, path)


@dataclass(frozen=True)
class DistributionPanel:
    """One panel of the error-distribution figure: its title, y label and one error series per
    estimate that has it, ``(estimate index, values in metres)``."""

    title: str
    ylabel: str
    series: list[tuple[int, Array]]


def distribution_panels(evaluations: Sequence[EstimateEvaluation]) -> list[DistributionPanel]:
    """The ATE panel, then one per RPE delta and one per RE length the evaluations hold."""
    ate = [(k, ev.ate.trans_m) for k, ev in enumerate(evaluations)]
    panels = [DistributionPanel("ATE", "ATE translation (m)", ate)]
    for key in sorted_labels(key for ev in evaluations for key in ev.rpe):
        unit = next(UNIT_NAMES[ev.rpe[key].unit] for ev in evaluations if key in ev.rpe)
        series = [(k, ev.rpe[key].trans_m) for k, ev in enumerate(evaluations) if key in ev.rpe]
        panels.append(DistributionPanel(f"RPE Δ {key} {unit}", "RPE translation (m)", series))
    for key in sorted_labels(key for ev in evaluations for key in ev.re):
        series = [(k, ev.re[key].trans_m) for k, ev in enumerate(evaluations) if key in ev.re]
        panels.append(DistributionPanel(f"RE {key} m", "RE translation (m)", series))
    return panels


def _can_violin(values: Array) -> bool:
    """A kernel density needs at least two distinct values."""
    return values.size >= 2 and float(np.ptp(values)) > 0.0


def _draw_box(ax: Axes, values: Array, position: float, colour: str) -> None:
    parts = ax.boxplot(
        [values],
        positions=[position],
        widths=0.5,
        patch_artist=True,
        medianprops={"color": "black"},
        flierprops={"marker": ".", "markersize": 3, "markeredgecolor": colour, "alpha": 0.5},
    )
    for box in parts["boxes"]:
        box.set_facecolor(colour)
        box.set_alpha(0.6)
    if not _can_violin(values):  # the box collapses to a line: show the value(s) themselves
        ax.plot(np.full(values.size, position), values, "D", color=colour, markersize=6, zorder=3)


def _draw_violin(ax: Axes, values: Array, position: float, colour: str) -> None:
    if not _can_violin(values):
        _draw_box(ax, values, position, colour)
        return
    parts = ax.violinplot([values], positions=[position], widths=0.7, showmedians=True)
    # Typed as one Collection in matplotlib's stubs, "bodies" is a list of them.
    for body in cast("list[Collection]", parts["bodies"]):
        body.set_facecolor(colour)
        body.set_edgecolor(colour)
        body.set_alpha(0.5)
    for name in ("cmins", "cmaxes", "cbars", "cmedians"):
        parts[name].set_color(colour if name != "cmedians" else "black")


def draw_distribution_panel(
    box_ax: Axes, violin_ax: Axes, panel: DistributionPanel, names: Sequence[str]
) -> None:
    colours = estimate_colours(len(names))
    positions = list(range(len(panel.series)))
    for pos, (k, values) in zip(positions, panel.series, strict=True):
        _draw_box(box_ax, values, pos, colours[k])
        _draw_violin(violin_ax, values, pos, colours[k])
    labels = [f"{names[k]}\n(n = {values.size})" for k, values in panel.series]
    rotation = 20 if len(labels) > 3 or max(len(names[k]) for k, _ in panel.series) > 14 else 0
    for ax, kind in ((box_ax, "box plot"), (violin_ax, "violin plot")):
        ax.set_xticks(positions, labels, rotation=rotation, ha="right" if rotation else "center")
        ax.set_xlim(-0.6, len(positions) - 0.4)
        ax.set_title(f"{panel.title}: {kind}", fontsize="medium")
        ax.grid(True, axis="y", alpha=0.3)
    box_ax.set_ylabel(panel.ylabel)


def plot_distributions(evaluations: Sequence[EstimateEvaluation], path: Path) -> Path:
    """Box and violin plots side by side of the translation errors of all estimates.

    One row of two panels for the ATE, then one per RPE delta and one per RE length (in
    increasing order). An estimate without a delta or length is left out of that row; a series
    with fewer than two distinct values is drawn as a box in the violin panel too.

    Args:
        evaluations: the evaluated estimates.
        path: the PNG to write.

    Returns:
        ``path``.
    """
    panels = distribution_panels(evaluations)
    names = [ev.name for ev in evaluations]
    fig = Figure(figsize=(10.0, 0.8 + 2.8 * len(panels)), layout="constrained")
    axes = fig.subplots(len(panels), 2, squeeze=False, sharey="row")
    for row, panel in zip(axes, panels, strict=True):
        draw_distribution_panel(row[0], row[1], panel, names)
    colours = estimate_colours(len(names))
    handles = [Patch(facecolor=c, alpha=0.6, label=n) for c, n in zip(colours, names, strict=True)]
    fig.legend(handles=handles, loc="outside upper center", ncols=min(len(handles), 4))
    return save_figure(fig, path)


def write_figures(
    ref_raw: Trajectory,
    ests_raw: Sequence[Trajectory],
    evaluations: Sequence[EstimateEvaluation],
    out_dir: Path,
) -> list[FigureInfo]:
    """Write every report figure into ``out_dir`` (created if missing).

    Args:
        ref_raw: the reference as read (reference frame).
        ests_raw: the estimates as read, each in its own frame, in the order of ``evaluations``.
        evaluations: the evaluated estimates.
        out_dir: the report folder.

    Returns:
        The figures, in reading order.

    Raises:
        ValueError: ``ests_raw`` and ``evaluations`` differ in length, or there is no estimate.
    """
    if len(ests_raw) != len(evaluations) or not evaluations:
        raise ValueError(
            f"need one raw trajectory per evaluation, got {len(ests_raw)} and {len(evaluations)}"
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    ref = ref_raw.name  # for the captions
    xlabel, _ = _time_axis(evaluations)
    plot_raw(ref_raw, ests_raw, out_dir / RAW_PNG)
    plot_aligned(evaluations, out_dir / ALIGNED_PNG, ref=ref_raw)
    plot_ate_over_time(evaluations, out_dir / ATE_TIME_PNG)
    plot_ate_over_distance(evaluations, out_dir / ATE_DISTANCE_PNG)
    plot_distributions(evaluations, out_dir / DISTRIBUTIONS_PNG)
    return [
        FigureInfo(
            RAW_PNG,
            "Trajectories as given",
            f"Reference ({ref}, black) and estimates as read, each in its own frame, before "
            "association and alignment; x-y plane (top view), metres.",
        ),
        FigureInfo(
            ALIGNED_PNG,
            "Aligned trajectories",
            f"Reference ({ref}, black) and the associated, aligned estimates in the reference "
            "frame; x-y plane (top view), metres; circles mark the first poses.",
        ),
        FigureInfo(
            ATE_TIME_PNG,
            "ATE over time",
            f"Translation part of the absolute trajectory error of every associated pose against "
            f"{xlabel}.",
        ),
        FigureInfo(
            ATE_DISTANCE_PNG,
            "ATE over distance",
            "Translation part of the absolute trajectory error of every associated pose against "
            "the distance travelled along the associated reference (m).",
        ),
        FigureInfo(
            DISTRIBUTIONS_PNG,
            "Error distributions",
            "Box plots (left; whiskers at 1.5 IQR, dots beyond) and violin plots (right; "
            "extremes and median marked) of the translation errors: ATE, RPE per delta and RE "
            "per sub-trajectory length, metres.",
        ),
    ]
