"""One estimate against one reference: associate, align, then ATE, RPE and RE with statistics."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vinenav.errors import EvaluationError
from vinenav.evaluation.alignment import Alignment, AlignMethod, estimate_alignment
from vinenav.evaluation.association import AssociationMode, associate
from vinenav.evaluation.metrics import (
    AbsoluteErrors,
    RelativeErrors,
    SegmentErrors,
    absolute_errors,
    relative_pose_errors,
    segment_errors,
)
from vinenav.evaluation.pairs import DeltaUnit
from vinenav.evaluation.stats import Statistics
from vinenav.types import Trajectory

MIN_ASSOCIATED = 3
THESIS_RE_LENGTHS_M = (0.5, 1.0, 1.5)


@dataclass(frozen=True)
class EvaluationOptions:
    """How to compare: association, alignment, RPE deltas and RE lengths (SI units)."""

    align: AlignMethod = AlignMethod.SE3
    n_to_align: int | None = None
    t_max_diff: float = 0.01
    t_offset_s: float = 0.0
    association: AssociationMode = AssociationMode.NEAREST
    rpe_deltas: tuple[float, ...] = (1.0,)
    rpe_unit: DeltaUnit = DeltaUnit.FRAMES
    all_pairs: bool = False
    pairs_from_reference: bool = False
    rel_tol: float = 0.1
    re_lengths_m: tuple[float, ...] = THESIS_RE_LENGTHS_M


def delta_label(value: float) -> str:
    """The key of a delta or length in tables and JSON: ``0.5``, ``1``, ``1.5``."""
    return f"{value:g}"


@dataclass(frozen=True)
class EstimateEvaluation:
    """Everything measured for one estimate.

    Attributes:
        name: the estimate's label.
        ref: reference poses associated with ``est``.
        est: the estimate's associated poses, as given (its own frame).
        aligned: ``est`` after ``alignment`` (reference frame).
        alignment: the transform applied.
        ate: per-pose absolute errors of ``aligned``.
        rpe: relative pose errors by delta label.
        re: sub-trajectory relative errors by length label.
        notes: what could not be computed and why (e.g. an RE length longer than the path).
    """

    name: str
    ref: Trajectory
    est: Trajectory
    aligned: Trajectory
    alignment: Alignment
    ate: AbsoluteErrors
    rpe: dict[str, RelativeErrors]
    re: dict[str, SegmentErrors]
    notes: list[str] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        """JSON-ready statistics: ``n``, ``ate``, ``rpe``, ``re`` (metres) and angular parts."""
        return {
            "n": len(self.ref),
            "ate": Statistics.of(self.ate.trans_m).as_dict(),
            "ate_rot_deg": Statistics.of(np.rad2deg(self.ate.rot_rad)).as_dict(),
            "rpe": {k: Statistics.of(v.trans_m).as_dict() for k, v in self.rpe.items()},
            "rpe_rot_deg": {
                k: Statistics.of(np.rad2deg(v.rot_rad)).as_dict() for k, v in self.rpe.items()
            },
            "re": {k: Statistics.of(v.trans_m).as_dict() for k, v in self.re.items()},
            "re_pct": {k: Statistics.of(v.trans_pct).as_dict() for k, v in self.re.items()},
            "re_yaw_deg": {
                k: Statistics.of(np.rad2deg(v.yaw_rad)).as_dict() for k, v in self.re.items()
            },
            "alignment": {
                "rotation": self.alignment.rotation.tolist(),
                "translation_m": self.alignment.translation.tolist(),
                "scale": self.alignment.scale,
            },
            "notes": list(self.notes),
        }


def paired(
    ref: Trajectory, est: Trajectory, options: EvaluationOptions
) -> tuple[Trajectory, Trajectory]:
    """The associated poses of ``ref`` and ``est``: equal lengths, one common time line.

    The common stamps are the reference's, unless a reference pose was used twice (nearest-stamp
    mode with the estimate the shorter side); then they are the estimate's, shifted by the offset.
    """
    assoc = associate(
        ref,
        est,
        t_max_diff=options.t_max_diff,
        t_offset_s=options.t_offset_s,
        mode=options.association,
    )
    if len(assoc) < MIN_ASSOCIATED:
        raise EvaluationError(
            f"only {len(assoc)} poses of '{est.name}' could be associated with '{ref.name}' "
            f"(t_max_diff {options.t_max_diff} s); at least {MIN_ASSOCIATED} are needed"
        )
    stamps = None
    if ref.stamps_s is not None and est.stamps_s is not None:
        ref_stamps = ref.stamps_s[assoc.ref_indices]
        stamps = (
            ref_stamps
            if np.all(np.diff(ref_stamps) > 0.0)
            else est.stamps_s[assoc.est_indices] + options.t_offset_s
        )

    def take(traj: Trajectory, idx: np.ndarray) -> Trajectory:
        return Trajectory(
            stamps, traj.positions_xyz[idx], traj.quats_xyzw[idx], traj.name, traj.frame_id
        )

    return take(ref, assoc.ref_indices), take(est, assoc.est_indices)


def evaluate(ref: Trajectory, est: Trajectory, options: EvaluationOptions) -> EstimateEvaluation:
    """Associate, align and measure ``est`` against ``ref``.

    Raises:
        EvaluationError: fewer than 3 associated poses, a degenerate alignment, or no RPE pair
            and no RE segment at all.
    """
    ref_a, est_a = paired(ref, est, options)
    alignment = estimate_alignment(ref_a, est_a, options.align, n_to_align=options.n_to_align)
    aligned = alignment.apply(est_a)
    notes: list[str] = []
    rpe: dict[str, RelativeErrors] = {}
    for delta in options.rpe_deltas:
        try:
            rpe[delta_label(delta)] = relative_pose_errors(
                ref_a,
                aligned,
                delta,
                options.rpe_unit,
                all_pairs=options.all_pairs,
                pairs_from_reference=options.pairs_from_reference,
                rel_tol=options.rel_tol,
            )
        except EvaluationError as exc:
            notes.append(f"RPE delta {delta_label(delta)} {options.rpe_unit.value}: {exc}")
    re: dict[str, SegmentErrors] = {}
    for length in options.re_lengths_m:
        try:
            re[delta_label(length)] = segment_errors(
                ref_a, aligned, length, rel_tol=options.rel_tol
            )
        except EvaluationError as exc:
            notes.append(f"RE length {delta_label(length)} m: {exc}")
    return EstimateEvaluation(
        name=est.name,
        ref=ref_a,
        est=est_a,
        aligned=aligned,
        alignment=alignment,
        ate=absolute_errors(ref_a, aligned),
        rpe=rpe,
        re=re,
        notes=notes,
    )
