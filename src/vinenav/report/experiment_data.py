"""What the experiment report shows: everything the pipeline measured, gathered in one record."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vinenav.evaluation.evaluate import EstimateEvaluation
from vinenav.recording import STAGES
from vinenav.types import Trajectory

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Series:
    """A time series: ``values[k]`` at ``stamps_s[k]`` (seconds)."""

    stamps_s: Array
    values: Array


@dataclass(frozen=True, eq=False)
class ExperimentReportData:
    """The inputs of the experiment page.

    Attributes:
        title: page title.
        description: one paragraph saying what was run (scenario or recording, seed, duration).
        landmarks_xy: (K, 2) reflective landmark positions in the world (map) frame, metres.
        references: trajectories that estimates are compared with, by name: ``truth`` (the
            simulator's pose, when there is one), ``lidar_lsq``, ``lidar_thesis``.
        estimates: every estimate as produced (its own frame), by name: ``ekf_gps``, ``ekf_vo``,
            ``ekf_fused``, ``wheel``, ``vo``, ``gnss``.
        evaluations: ``evaluations[reference][alignment][estimate]`` — alignment is ``posyaw``
            (the primary one) and ``se3`` etc.
        primary_alignment: the alignment the tables use.
        gnss_fix_quality: NMEA fix quality over time (0 invalid, 1 single, 2 DGPS, 4 RTK fixed,
            5 RTK float), or ``None`` without GNSS.
        vo_inliers: PnP inliers per frame over time (0 for lost frames), or ``None`` without VO.
        vo_lost_stamps_s: stamps of frames where tracking was lost.
        filter_counts: per filter, per sensor: counters (fused, rejected, skipped…) and the
            innovation diagnostics (mean NIS, ideal NIS, NIS in 95 % band (%)).
        stage_seconds: wall time of each pipeline stage (``cached`` ones near 0).
        notes: what was skipped and why (missing topics, RE lengths longer than the path…).
        thesis_tables: print the thesis' Tables 2–3 beside vinenav's numbers (the thesis replica).
        reference: what the estimates were scored against: ``truth``, ``file``, ``rtk_gnss``,
            ``gnss`` (weak: the fixes some filters fuse) or ``none`` (no ground truth).
        plan_lines: the run's plan (roles, topics, stages), as printed.
        gnss_filters: the filters that fuse the GNSS odometry (from the plan).
        gnss_first_fix_s: stamp (s) of the first GNSS measurement the filters could fuse, or
            ``None`` without GNSS.
        t_max_diff_s: the association window of every score (s): poses are paired when their
            stamps differ by at most this; ``None`` when not known.
        reference_file: the trajectory file given as the reference (``reference == "file"``).
        reference_name: the name of the run's reference in ``evaluations`` (a reference file's
            stem; ``""``: the same as ``reference``).
    """

    title: str
    description: str
    landmarks_xy: Array
    references: dict[str, Trajectory]
    estimates: dict[str, Trajectory]
    evaluations: dict[str, dict[str, dict[str, EstimateEvaluation]]]
    primary_alignment: str
    gnss_fix_quality: Series | None = None
    vo_inliers: Series | None = None
    vo_lost_stamps_s: Array = field(default_factory=lambda: np.zeros(0))
    filter_counts: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    stage_seconds: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    thesis_tables: bool = True
    reference: str = STAGES.truth
    plan_lines: list[str] = field(default_factory=list)
    gnss_filters: tuple[str, ...] = ()
    gnss_first_fix_s: float | None = None
    t_max_diff_s: float | None = None
    reference_file: Path | None = None
    reference_name: str = ""
