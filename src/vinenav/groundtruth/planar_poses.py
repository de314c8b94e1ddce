"""The ground truth as it leaves the package: planar poses of ``base_link``, their covariances,
their gaps, and the same as a 6-DoF :class:`~vinenav.types.Trajectory`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.types import Trajectory

Array = NDArray[np.float64]
UNMEASURED_VARIANCE = 1.0e6
"""Variance given to z, roll and pitch, which a 2-D scanner does not measure."""


@dataclass(frozen=True, eq=False)
class PlanarPoses:
    """M poses ``x, y, ψ`` (m, m, rad) of ``base_link`` in ``frame_id``.

    Attributes:
        stamps_s: (M,) increasing stamps, seconds.
        poses: (M, 3) the poses.
        covs: (M, 3, 3) their covariances, or ``None`` (the thesis method has none).
        name: a label (``lidar_landmarks``, ``thesis``).
        frame_id: the fixed frame.
    """

    stamps_s: Array
    poses: Array
    covs: Array | None
    name: str
    frame_id: str

    def trajectory(self) -> Trajectory:
        """The poses with z, roll and pitch 0."""
        n = len(self.stamps_s)
        positions = np.column_stack((self.poses[:, 0], self.poses[:, 1], np.zeros(n)))
        half = self.poses[:, 2] / 2.0
        quats = np.column_stack((np.zeros(n), np.zeros(n), np.sin(half), np.cos(half)))
        return Trajectory(self.stamps_s, positions, quats, name=self.name, frame_id=self.frame_id)

    def covariances_6d(self) -> Array:
        """(M, 6, 6) covariances of x y z roll pitch yaw: the planar block, z/roll/pitch
        unmeasured; zeros throughout when there is no covariance."""
        covs = np.zeros((len(self.stamps_s), 6, 6))
        if self.covs is None:
            return covs
        index = np.array([0, 1, 5])
        covs[:, index[:, None], index[None, :]] = self.covs
        for axis in (2, 3, 4):
            covs[:, axis, axis] = UNMEASURED_VARIANCE
        return covs


def gaps(stamps_s: Array, has_pose: NDArray[np.bool_]) -> tuple[int, float]:
    """Runs of scans without a pose between the first and the last pose, and the longest one
    (seconds between the poses around it)."""
    indices = np.flatnonzero(has_pose)
    if indices.size < 2:
        return 0, 0.0
    jumps = np.diff(indices) > 1
    spans = (stamps_s[indices[1:]] - stamps_s[indices[:-1]])[jumps]
    return int(jumps.sum()), float(spans.max()) if spans.size else 0.0
