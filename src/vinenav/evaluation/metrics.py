"""Absolute trajectory error, relative pose error and relative error over sub-trajectories.

Inputs are associated trajectories (pose ``k`` of the reference goes with pose ``k`` of the
estimate), already aligned where the metric needs it. Notation as in the TUM RGB-D benchmark:
``Q_k`` reference poses, ``P_k`` estimated poses, both ``T_world_body``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav import geometry
from vinenav.errors import EvaluationError
from vinenav.evaluation.pairs import DeltaUnit, PairArray, select_pairs
from vinenav.types import Trajectory

Array = NDArray[np.float64]


@dataclass(frozen=True)
class AbsoluteErrors:
    """Per-pose absolute errors.

    Attributes:
        stamps_s: (N,) stamps of the associated poses (``None`` without stamps).
        distances_m: (N,) path length along the reference up to each pose.
        trans_m: (N,) ``‖p_k − q_k‖``, metres.
        rot_rad: (N,) angle of ``R(P_k)ᵀ R(Q_k)``, radians.
    """

    stamps_s: Array | None
    distances_m: Array
    trans_m: Array
    rot_rad: Array


@dataclass(frozen=True)
class RelativeErrors:
    """Relative pose errors ``E = (Q_i⁻¹ Q_j)⁻¹ (P_i⁻¹ P_j)`` over pose pairs ``(i, j)``.

    Attributes:
        delta: the pair separation, in ``unit``.
        unit: frames, metres, radians or degrees.
        pairs: (K, 2) pose indices.
        trans_m: (K,) ``‖t(E)‖``, metres.
        rot_rad: (K,) rotation angle of ``E``, radians.
    """

    delta: float
    unit: DeltaUnit
    pairs: PairArray
    trans_m: Array
    rot_rad: Array


@dataclass(frozen=True)
class SegmentErrors:
    """Relative error over sub-trajectories of one length (Zhang & Scaramuzza, IROS 2018).

    Every pose starts a sub-trajectory that ends where the reference has travelled
    ``length_m``; the estimated sub-trajectory is aligned to the reference at its first pose and
    the error is read at its last pose, expressed in the world frame.

    Attributes:
        length_m: nominal sub-trajectory length.
        pairs: (K, 2) start and end indices.
        trans_m: (K,) end-point position error, metres.
        trans_pct: (K,) the same as a percentage of ``length_m``.
        yaw_rad: (K,) absolute end-point heading error, radians in [0, π].
    """

    length_m: float
    pairs: PairArray
    trans_m: Array
    trans_pct: Array
    yaw_rad: Array


def _check_paired(ref: Trajectory, est: Trajectory) -> None:
    if len(ref) != len(est):
        raise EvaluationError(
            f"metrics need associated trajectories, got {len(ref)} and {len(est)} poses"
        )
    if len(ref) == 0:
        raise EvaluationError("metrics need at least one associated pose")


def absolute_errors(ref: Trajectory, est: Trajectory) -> AbsoluteErrors:
    """Per-pose translation and rotation error of aligned, associated ``est`` against ``ref``."""
    _check_paired(ref, est)
    trans = np.linalg.norm(est.positions_xyz - ref.positions_xyz, axis=1)
    rot = geometry.rotation_angles(np.swapaxes(est.rotations, -1, -2) @ ref.rotations)
    return AbsoluteErrors(ref.stamps_s, ref.distances_m, trans, rot)


def _relative_error_parts(
    ref: Trajectory, est: Trajectory, pairs: PairArray
) -> tuple[Array, Array, Array]:
    """Rotation ``R(E)`` (K,3,3), translation ``t(E)`` (K,3) and ``R(Q_j)`` for each pair."""
    i, j = pairs[:, 0], pairs[:, 1]
    Rq, Rp = ref.rotations, est.rotations
    q, p = ref.positions_xyz, est.positions_xyz
    RqiT = np.swapaxes(Rq[i], -1, -2)
    RpiT = np.swapaxes(Rp[i], -1, -2)
    rq_rel = RqiT @ Rq[j]  # R(Q_i⁻¹ Q_j)
    rp_rel = RpiT @ Rp[j]  # R(P_i⁻¹ P_j)
    tq_rel = np.einsum("kab,kb->ka", RqiT, q[j] - q[i])
    tp_rel = np.einsum("kab,kb->ka", RpiT, p[j] - p[i])
    rq_rel_T = np.swapaxes(rq_rel, -1, -2)
    rot_e = rq_rel_T @ rp_rel
    trans_e = np.einsum("kab,kb->ka", rq_rel_T, tp_rel - tq_rel)
    return rot_e, trans_e, Rq[j]


def relative_pose_errors(
    ref: Trajectory,
    est: Trajectory,
    delta: float,
    unit: DeltaUnit = DeltaUnit.FRAMES,
    *,
    all_pairs: bool = False,
    pairs_from_reference: bool = False,
    rel_tol: float = 0.1,
) -> RelativeErrors:
    """RPE of associated ``est`` against ``ref`` for pairs ``delta`` apart (evo's semantics).

    Pairs are chosen on the estimate (or on the reference with ``pairs_from_reference``).
    """
    _check_paired(ref, est)
    pairs = select_pairs(
        ref if pairs_from_reference else est, delta, unit, all_pairs=all_pairs, rel_tol=rel_tol
    )
    rot_e, trans_e, _ = _relative_error_parts(ref, est, pairs)
    return RelativeErrors(
        float(delta),
        unit,
        pairs,
        np.linalg.norm(trans_e, axis=1),
        geometry.rotation_angles(rot_e),
    )


def segment_pairs(distances_m: Array, length_m: float, rel_tol: float) -> PairArray:
    """For every start pose, the first pose ``length_m`` or more further along the path.

    Sub-trajectories longer than ``length_m · (1 + rel_tol)`` (a gap in the data) are dropped.
    """
    starts = np.arange(distances_m.size, dtype=np.intp)
    # A length reached up to rounding (1e-9 relative) counts as reached.
    ends = np.searchsorted(distances_m, distances_m + length_m * (1.0 - 1e-9), side="left")
    inside = ends < distances_m.size
    starts, ends = starts[inside], ends[inside].astype(np.intp)
    travelled = distances_m[ends] - distances_m[starts]
    keep = travelled <= length_m * (1.0 + rel_tol)
    return np.column_stack((starts[keep], ends[keep])).reshape(-1, 2)


def segment_errors(
    ref: Trajectory, est: Trajectory, length_m: float, *, rel_tol: float = 0.1
) -> SegmentErrors:
    """Relative error over all sub-trajectories of ``length_m`` (measured along the reference).

    Raises:
        EvaluationError: non-positive length, or the reference is shorter than ``length_m``.
    """
    _check_paired(ref, est)
    if not np.isfinite(length_m) or length_m <= 0.0:
        raise EvaluationError(f"sub-trajectory length must be positive, got {length_m}")
    pairs = segment_pairs(ref.distances_m, length_m, rel_tol)
    if pairs.shape[0] == 0:
        raise EvaluationError(
            f"no sub-trajectory of {length_m} m on '{ref.name}' ({ref.length_m:.3f} m of path)"
        )
    rot_e, trans_e, rq_end = _relative_error_parts(ref, est, pairs)
    trans = np.linalg.norm(trans_e, axis=1)
    # The error rotation expressed in the world frame: R(Q_j) R(E) R(Q_j)ᵀ; its heading part.
    rot_world = rq_end @ rot_e @ np.swapaxes(rq_end, -1, -2)
    yaw = np.abs(geometry.wrap_angle(geometry.yaws_from_matrices(rot_world)))
    return SegmentErrors(float(length_m), pairs, trans, 100.0 * trans / length_m, yaw)
