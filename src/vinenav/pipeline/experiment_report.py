"""Gathering what the experiment report shows from the stage folders and the recording."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.evaluation.evaluate import EstimateEvaluation
from vinenav.io.landmarks import read_landmarks
from vinenav.io.trajectories import read_tum
from vinenav.pipeline.experiment_config import ExperimentConfig
from vinenav.pipeline.experiment_setup import fix_qualities
from vinenav.pipeline.experiment_stages import FRONT_END_FILES
from vinenav.pipeline.recording_plan import RecordingPlan
from vinenav.pipeline.stage_files import FILTER_COUNTS, VO_FRAMES
from vinenav.recording import GNSS_ODOM_TOPIC, LANDMARKS_FILE, STAGES
from vinenav.report.experiment_data import ExperimentReportData, Series
from vinenav.types import Trajectory


def landmarks_xy(bag: Path) -> np.ndarray:
    """(K, 2) landmark positions from ``BAG/landmarks.csv`` (empty when there is none)."""
    path = bag / LANDMARKS_FILE
    if not path.is_file():
        return np.zeros((0, 2))
    return read_landmarks(path).positions_xy


def gnss_quality(bag: Path, topic: str | None) -> Series | None:
    """Fix quality over time from the recording's GNSS topic (``None`` without one)."""
    if topic is None:
        return None
    stamps, quality = fix_qualities(bag, topic)
    return Series(stamps, quality.astype(np.float64))


def vo_frames(folder: Path | None) -> tuple[Series | None, np.ndarray]:
    """Inliers per frame and the stamps of lost frames, from the VO stage's CSV."""
    if folder is None or not (folder / VO_FRAMES).is_file():
        return None, np.zeros(0)
    table = np.loadtxt(folder / VO_FRAMES, delimiter=",", skiprows=1, ndmin=2)
    lost = table[:, 2] > 0.5
    return Series(table[:, 0], np.where(lost, 0.0, table[:, 1])), table[lost, 0]


def filter_counts(folders: dict[str, Path], names: list[str]) -> dict[str, Any]:
    """Per filter, per sensor, the fused / rejected / skipped counters its stage recorded, and
    the innovation consistency: mean NIS, its ideal value (the measured dimension) and the share
    of corrections inside the 95 % chi-square band."""
    out: dict[str, Any] = {}
    for name in names:
        path = folders.get(name, Path("/nonexistent")) / FILTER_COUNTS
        if not path.is_file():
            continue
        record = json.loads(path.read_text(encoding="utf-8"))
        per_sensor = {sensor: dict(c) for sensor, c in record["counts"].items()}
        for sensor, nis in record.get("innovations", {}).items():
            per_sensor.setdefault(sensor, {}).update(
                {
                    "mean NIS": nis["mean_nis"],
                    "ideal NIS": nis["mean_dof"],
                    "NIS in 95 % band (%)": nis["in_band_pct"],
                }
            )
        out[name] = per_sensor
    return out


def gnss_filters(plan: RecordingPlan, filters: list[str]) -> tuple[str, ...]:
    """The filters of the run that fuse the GNSS stage's odometry."""
    return tuple(
        s.name for s in plan.stages if s.name in filters and s.runs and GNSS_ODOM_TOPIC in s.inputs
    )


def gnss_first_fix_s(folders: dict[str, Path], quality: Series | None) -> float | None:
    """Stamp (s) of the first GNSS odometry the filters could fuse (the GNSS stage's TUM), else
    of the first valid fix of the recording; ``None`` without GNSS."""
    folder = folders.get(STAGES.gnss)
    path = None if folder is None else folder / FRONT_END_FILES[STAGES.gnss]
    if path is not None and path.is_file():
        stamps = read_tum(path).stamps_s
        if stamps is not None and stamps.size:
            return float(stamps[0])
    if quality is not None and np.any(quality.values > 0.0):
        return float(quality.stamps_s[quality.values > 0.0][0])
    return None


def _filter_words(name: str, plan: RecordingPlan | None) -> str:
    """A filter's name, with why it did not run when the plan skipped it."""
    planned = None if plan is None else plan.planned(name)
    if planned is None or planned.runs:
        return name
    return f"{name} (skipped: {planned.reason})" if planned.reason else f"{name} (skipped)"


def describe(
    config: ExperimentConfig,
    bag: Path,
    references: dict[str, Trajectory],
    filters: list[str],
    plan: RecordingPlan | None = None,
) -> str:
    """One paragraph on what was run."""
    if config.bag is not None:
        source = f"the recording {bag}"
    else:
        scenario = config.scenario
        name = (scenario.preset or str(scenario.path)) if scenario else "?"
        source = f"the simulated scenario '{name}' (seed {config.seed})"
    truth = references.get("truth")
    span = ""
    if truth is not None and truth.stamps_s is not None and len(truth) > 1:
        span = (
            f", {truth.stamps_s[-1] - truth.stamps_s[0]:.1f} s and {truth.length_m:.2f} m "
            "of true path"
        )
    names = ", ".join(_filter_words(name, plan) for name in filters) or "no filter"
    return (
        f"Experiment '{config.name}' on {source}{span}. Filters: {names}. Alignments: "
        f"{', '.join(a.value for a in config.alignments)} (the first is used in the tables)."
    )


def report_data(
    config: ExperimentConfig,
    bag: Path,
    plan: RecordingPlan,
    filters: list[str],
    folders: dict[str, Path],
    references: dict[str, Trajectory],
    estimates: dict[str, Trajectory],
    evaluations: dict[str, dict[str, dict[str, EstimateEvaluation]]],
    stage_seconds: dict[str, float],
    notes: list[str],
) -> ExperimentReportData:
    """The :class:`ExperimentReportData` of a finished run."""
    inliers, lost = vo_frames(folders.get("vo"))
    quality = gnss_quality(bag, plan.topic("gnss"))
    return ExperimentReportData(
        title=f"vinenav experiment: {config.name}",
        description=describe(config, bag, references, filters, plan),
        landmarks_xy=landmarks_xy(bag) if bag.is_dir() else np.zeros((0, 2)),
        references=references,
        estimates=estimates,
        evaluations=evaluations,
        primary_alignment=config.alignments[0].value,
        gnss_fix_quality=quality,
        vo_inliers=inliers,
        vo_lost_stamps_s=lost,
        filter_counts=filter_counts(folders, filters),
        reference=plan.reference,
        plan_lines=plan.lines(),
        stage_seconds=stage_seconds,
        notes=notes,
        thesis_tables=config.scenario is not None and config.scenario.preset == "thesis_straight",
        gnss_filters=gnss_filters(plan, filters),
        gnss_first_fix_s=gnss_first_fix_s(folders, quality),
        t_max_diff_s=config.t_max_diff_s,
        reference_file=config.reference if plan.reference == "file" else None,
        reference_name=plan.reference_name,
    )
