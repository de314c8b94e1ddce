"""Shared record types: what every stage of vinenav reads and writes.

A :class:`Trajectory` is a time-ordered sequence of 6-DoF poses of one body frame expressed in one
fixed frame (``T_frame_body``): positions in metres, orientations as unit quaternions (xyzw), stamps
in seconds (float64). Instances are immutable by convention: functions return new trajectories and
never modify the arrays of their arguments.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from vinenav import geometry
from vinenav.errors import TrajectoryError

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Poses ``T_frame_body`` over time.

    Attributes:
        stamps_s: (N,) strictly increasing stamps in seconds, or ``None`` for formats without time
            (KITTI without a times file), which can only be associated pose by pose.
        positions_xyz: (N, 3) positions of the body origin in the fixed frame, metres.
        quats_xyzw: (N, 4) unit quaternions of the body orientation in the fixed frame.
        name: a label (by default the file's stem).
        frame_id: the fixed frame, when known.
    """

    stamps_s: Array | None
    positions_xyz: Array
    quats_xyzw: Array
    name: str = "trajectory"
    frame_id: str = ""

    def __post_init__(self) -> None:
        try:
            positions = geometry.check_points(self.positions_xyz, "positions_xyz")
            quats = geometry.check_quats_xyzw(self.quats_xyzw, "quats_xyzw")
        except ValueError as exc:
            raise TrajectoryError(f"trajectory '{self.name}': {exc}") from None
        if positions.shape[0] != quats.shape[0]:
            raise TrajectoryError(
                f"trajectory '{self.name}': {positions.shape[0]} positions but "
                f"{quats.shape[0]} orientations"
            )
        if not np.all(np.isfinite(positions)):
            raise TrajectoryError(f"trajectory '{self.name}': positions hold NaN or inf")
        object.__setattr__(self, "positions_xyz", positions)
        object.__setattr__(self, "quats_xyzw", quats)
        if self.stamps_s is not None:
            stamps = np.asarray(self.stamps_s, dtype=np.float64)
            if stamps.shape != (positions.shape[0],):
                raise TrajectoryError(
                    f"trajectory '{self.name}': stamps have shape {stamps.shape}, "
                    f"expected ({positions.shape[0]},)"
                )
            if not np.all(np.isfinite(stamps)):
                raise TrajectoryError(f"trajectory '{self.name}': stamps hold NaN or inf")
            if stamps.size > 1 and not np.all(np.diff(stamps) > 0.0):
                raise TrajectoryError(
                    f"trajectory '{self.name}': stamps are not strictly increasing"
                )
            object.__setattr__(self, "stamps_s", stamps)

    def __len__(self) -> int:
        return int(self.positions_xyz.shape[0])

    @classmethod
    def from_poses(
        cls,
        stamps_s: Array | None,
        poses: Array,
        name: str = "trajectory",
        frame_id: str = "",
    ) -> Trajectory:
        """Build from homogeneous transforms (N, 4, 4); the rotation blocks must be orthonormal."""
        poses = np.asarray(poses, dtype=np.float64)
        if poses.ndim != 3 or poses.shape[1:] != (4, 4):
            raise TrajectoryError(
                f"trajectory '{name}': poses must be (N, 4, 4), got {poses.shape}"
            )
        quats = geometry.quats_xyzw_from_matrices(poses[:, :3, :3])
        return cls(stamps_s, poses[:, :3, 3].copy(), quats, name=name, frame_id=frame_id)

    @cached_property
    def rotations(self) -> Array:
        """(N, 3, 3) rotation matrices of the orientations."""
        return geometry.matrices_from_quats_xyzw(self.quats_xyzw)

    @cached_property
    def poses(self) -> Array:
        """(N, 4, 4) homogeneous transforms ``T_frame_body``."""
        return geometry.poses_from_parts(self.positions_xyz, self.rotations)

    @cached_property
    def distances_m(self) -> Array:
        """(N,) path length travelled from the first pose, metres (0 at index 0)."""
        steps = np.linalg.norm(np.diff(self.positions_xyz, axis=0), axis=1)
        return np.concatenate(([0.0], np.cumsum(steps)))

    @property
    def length_m(self) -> float:
        """Total path length, metres."""
        return float(self.distances_m[-1]) if len(self) else 0.0

    def select(self, indices: NDArray[np.intp]) -> Trajectory:
        """A new trajectory holding the poses at ``indices`` (which must keep time order)."""
        stamps = None if self.stamps_s is None else self.stamps_s[indices]
        return Trajectory(
            stamps,
            self.positions_xyz[indices],
            self.quats_xyzw[indices],
            name=self.name,
            frame_id=self.frame_id,
        )

    def with_name(self, name: str) -> Trajectory:
        """The same poses under another label."""
        return Trajectory(self.stamps_s, self.positions_xyz, self.quats_xyzw, name, self.frame_id)
