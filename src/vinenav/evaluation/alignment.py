"""Aligning an estimated trajectory to a reference before measuring absolute error.

All methods estimate a similarity ``x_ref ≈ s · R · x_est + t`` from paired positions (the first
``n_to_align`` pairs, or all) and return it as an :class:`Alignment`; applying it gives a new
trajectory: positions ``s R p + t`` and orientations ``R q``.

Methods:
    se3     rotation + translation, Umeyama (1991) least squares.
    sim3    rotation + translation + scale, Umeyama.
    scale   the Umeyama scale only (no rotation or translation), as evo's ``-s`` alone.
    posyaw  translation + rotation about the vertical (4-DoF): for a ground robot whose roll and
            pitch are observable (IMU gravity), the only unobservable part is position and yaw.
    origin  the rigid transform that makes the first estimated pose equal the first reference one.
    none    identity.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from vinenav import geometry
from vinenav.errors import EvaluationError
from vinenav.types import Trajectory

Array = NDArray[np.float64]


class AlignMethod(StrEnum):
    """Which transformation group to align with."""

    SE3 = "se3"
    SIM3 = "sim3"
    SCALE = "scale"
    POSYAW = "posyaw"
    ORIGIN = "origin"
    NONE = "none"


@dataclass(frozen=True)
class Alignment:
    """A similarity transform ``p ↦ scale · rotation @ p + translation`` (reference ← estimate)."""

    rotation: Array
    translation: Array
    scale: float = 1.0

    @classmethod
    def identity(cls) -> Alignment:
        """The transform that changes nothing."""
        return cls(np.eye(3), np.zeros(3), 1.0)

    def apply(self, traj: Trajectory) -> Trajectory:
        """A new trajectory with this transform applied to every pose of ``traj``."""
        positions = self.scale * traj.positions_xyz @ self.rotation.T + self.translation
        rotation_xyzw = geometry.quats_xyzw_from_matrices(self.rotation[None])
        quats = geometry.quat_products_xyzw(rotation_xyzw, traj.quats_xyzw)
        return Trajectory(traj.stamps_s, positions, quats, traj.name, traj.frame_id)

    @property
    def yaw_rad(self) -> float:
        """Yaw of the rotation part, radians."""
        return float(np.arctan2(self.rotation[1, 0], self.rotation[0, 0]))


def umeyama(
    source_xyz: Array, target_xyz: Array, *, with_scale: bool
) -> tuple[Array, Array, float]:
    """Least-squares ``R, t, s`` with ``target ≈ s R source + t`` (Umeyama, PAMI 1991).

    Args:
        source_xyz: (N, 3) points to be moved.
        target_xyz: (N, 3) points they should land on.
        with_scale: estimate ``s`` (else ``s = 1``).

    Raises:
        EvaluationError: fewer than 3 points or the cross-covariance has rank < 2 (collinear).
    """
    n = source_xyz.shape[0]
    if n < 3:
        raise EvaluationError(f"alignment needs at least 3 paired poses, got {n}")
    mean_s = source_xyz.mean(axis=0)
    mean_t = target_xyz.mean(axis=0)
    centred_s = source_xyz - mean_s
    centred_t = target_xyz - mean_t
    var_s = float(np.sum(centred_s**2)) / n
    # Cross-covariance Σ_ts = (1/n) Σ (t_i - μ_t)(s_i - μ_s)^T, then its SVD U D V^T.
    cov = centred_t.T @ centred_s / n
    u, d, vt = np.linalg.svd(cov)
    if np.count_nonzero(d > np.finfo(np.float64).eps) < 2:
        raise EvaluationError(
            "degenerate alignment: the paired positions are (nearly) collinear or identical"
        )
    sign = np.ones(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0.0:
        sign[2] = -1.0
    rotation = (u * sign) @ vt
    scale = float(np.sum(d * sign) / var_s) if with_scale else 1.0
    translation = mean_t - scale * rotation @ mean_s
    return rotation, translation, scale


def posyaw(source_xyz: Array, target_xyz: Array) -> tuple[Array, Array]:
    """Least-squares yaw rotation ``R_z`` and translation with ``target ≈ R_z source + t``.

    Closed form: after centring, the yaw maximising Σ target_i · R_z source_i is
    ``atan2(Σ (x_s y_t − y_s x_t), Σ (x_s x_t + y_s y_t))``.

    Raises:
        EvaluationError: fewer than 2 points, or all centred points lie on the z axis.
    """
    n = source_xyz.shape[0]
    if n < 2:
        raise EvaluationError(f"position+yaw alignment needs at least 2 paired poses, got {n}")
    mean_s = source_xyz.mean(axis=0)
    mean_t = target_xyz.mean(axis=0)
    cs = source_xyz - mean_s
    ct = target_xyz - mean_t
    sin_sum = float(np.sum(cs[:, 0] * ct[:, 1] - cs[:, 1] * ct[:, 0]))
    cos_sum = float(np.sum(cs[:, 0] * ct[:, 0] + cs[:, 1] * ct[:, 1]))
    if np.hypot(sin_sum, cos_sum) <= np.finfo(np.float64).eps * max(1.0, n):
        raise EvaluationError("degenerate position+yaw alignment: no horizontal extent")
    rotation = geometry.yaw_rotation(float(np.arctan2(sin_sum, cos_sum)))
    return rotation, mean_t - rotation @ mean_s


def estimate_alignment(
    ref: Trajectory,
    est: Trajectory,
    method: AlignMethod,
    *,
    n_to_align: int | None = None,
) -> Alignment:
    """The transform that aligns ``est`` to ``ref`` (paired pose by pose, equal lengths).

    Args:
        ref: associated reference poses.
        est: associated estimated poses, same length as ``ref``.
        method: transformation group.
        n_to_align: use only the first ``n`` pairs (all when ``None``).
    """
    if len(ref) != len(est):
        raise EvaluationError(f"alignment needs paired poses, got {len(ref)} and {len(est)}")
    n = len(ref) if n_to_align is None else n_to_align
    if n < 1:
        raise EvaluationError(f"n_to_align must be >= 1, got {n}")
    src = est.positions_xyz[:n]
    dst = ref.positions_xyz[:n]
    if method is AlignMethod.NONE:
        return Alignment.identity()
    if method is AlignMethod.ORIGIN:
        if len(ref) == 0:
            raise EvaluationError("origin alignment of an empty trajectory")
        T = ref.poses[0] @ geometry.inverse_poses(est.poses[0])
        return Alignment(T[:3, :3].copy(), T[:3, 3].copy(), 1.0)
    if method is AlignMethod.POSYAW:
        rotation, translation = posyaw(src, dst)
        return Alignment(rotation, translation, 1.0)
    rotation, translation, scale = umeyama(
        src, dst, with_scale=method in (AlignMethod.SIM3, AlignMethod.SCALE)
    )
    if method is AlignMethod.SCALE:
        return Alignment(np.eye(3), np.zeros(3), scale)
    return Alignment(rotation, translation, scale)
