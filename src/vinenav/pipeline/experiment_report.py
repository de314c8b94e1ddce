"""Gathering what the experiment report shows from the stage folders and the recording."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.evaluation.evaluate import EstimateEvaluation
from vinenav.io.rosbag.read import list_topics, read_samples
from vinenav.odometry.gnss import fix_quality_of
from vinenav.pipeline.experiment_config import ExperimentConfig
from vinenav.pipeline.stage_files import FILTER_COUNTS, VO_FRAMES
from vinenav.report.experiment_data import ExperimentReportData, Series
from vinenav.types import NavSatFixSample, Trajectory

LANDMARKS_FILE = "landmarks.csv"


def landmarks_xy(bag: Path) -> np.ndarray:
    """(K, 2) landmark positions from ``BAG/landmarks.csv`` (empty when there is none)."""
    path = bag / LANDMARKS_FILE
    if not path.is_file():
        return np.zeros((0, 2))
    with path.open(encoding="utf-8") as handle:
        rows = [(float(r["x_m"]), float(r["y_m"])) for r in csv.DictReader(handle)]
    return np.asarray(rows, dtype=np.float64).reshape(-1, 2)


def gnss_quality(bag: Path, topics: set[str]) -> Series | None:
    """Fix quality over time from the recording's ``/gps/fix``."""
    if "/gps/fix" not in topics:
        return None
    stamps, quality = [], []
    for message in read_samples(bag, ["/gps/fix"]):
        sample = message.sample
        if isinstance(sample, NavSatFixSample):
            stamps.append(sample.stamp_s)
            quality.append(float(fix_quality_of(sample)))
    return Series(np.asarray(stamps), np.asarray(quality))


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


def describe(config: ExperimentConfig, bag: Path, references: dict[str, Trajectory]) -> str:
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
    filters = ", ".join(config.filters) or "no filter"
    return (
        f"Experiment '{config.name}' on {source}{span}. Filters: {filters}. Alignments: "
        f"{', '.join(a.value for a in config.alignments)} (the first is used in the tables)."
    )


def report_data(
    config: ExperimentConfig,
    bag: Path,
    folders: dict[str, Path],
    references: dict[str, Trajectory],
    estimates: dict[str, Trajectory],
    evaluations: dict[str, dict[str, dict[str, EstimateEvaluation]]],
    summary: dict[str, Any],
    stage_seconds: dict[str, float],
    notes: list[str],
) -> ExperimentReportData:
    """The :class:`ExperimentReportData` of a finished run."""
    inliers, lost = vo_frames(folders.get("vo"))
    return ExperimentReportData(
        title=f"vinenav experiment: {config.name}",
        description=describe(config, bag, references),
        landmarks_xy=landmarks_xy(bag) if bag.is_dir() else np.zeros((0, 2)),
        references=references,
        estimates=estimates,
        evaluations=evaluations,
        primary_alignment=config.alignments[0].value,
        summary=summary,
        gnss_fix_quality=gnss_quality(bag, set(list_topics(bag))),
        vo_inliers=inliers,
        vo_lost_stamps_s=lost,
        filter_counts=filter_counts(folders, list(config.filters)),
        stage_seconds=stage_seconds,
        notes=notes,
        thesis_tables=config.scenario is not None and config.scenario.preset == "thesis_straight",
    )
