"""The local map of frame-to-map odometry: 3-D points with descriptors, and recent keyframes.

Points are in the odometry frame (the first camera pose), metres. Each point keeps the descriptor
of the keyframe that created it and the index of the last frame that matched it; when the map
outgrows its limit, the points seen longest ago go first. Keyframes keep their pose and their
observations (point id, undistorted normalised coordinates, measured depth) for the local bundle
adjustment.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
IdArray = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class Keyframe:
    """A keyframe: its pose and what it observed.

    Attributes:
        frame_index: index of the frame in the input stream.
        T_odom_cam: (4, 4) camera pose in the odometry frame.
        point_ids: (K,) ids of the map points it observed.
        xy_norm: (K, 2) undistorted normalised coordinates of those observations.
        depth_m: (K,) measured depth of each observation (NaN where unknown), metres.
    """

    frame_index: int
    T_odom_cam: Array
    point_ids: IdArray
    xy_norm: Array
    depth_m: Array


class LocalMap:
    """Map points (ids, positions, descriptors, last-seen frame) and a window of keyframes."""

    def __init__(self, max_points: int, window: int) -> None:
        self.max_points = max_points
        self.ids: IdArray = np.zeros(0, dtype=np.int64)
        self.points_xyz: Array = np.zeros((0, 3))
        self.descriptors: NDArray[Any] | None = None
        self.last_seen: IdArray = np.zeros(0, dtype=np.int64)
        self.keyframes: deque[Keyframe] = deque(maxlen=max(window, 1))
        self._next_id = 0

    def __len__(self) -> int:
        return int(self.ids.size)

    def clear(self) -> None:
        """Forget every point and keyframe (tracking is re-initialised)."""
        self.ids = np.zeros(0, dtype=np.int64)
        self.points_xyz = np.zeros((0, 3))
        self.descriptors = None
        self.last_seen = np.zeros(0, dtype=np.int64)
        self.keyframes.clear()

    def add_points(self, points_xyz: Array, descriptors: NDArray[Any], frame_index: int) -> IdArray:
        """Append points (N, 3) in the odometry frame with their descriptors; return their ids."""
        n = points_xyz.shape[0]
        new_ids = np.arange(self._next_id, self._next_id + n, dtype=np.int64)
        self._next_id += n
        self.ids = np.concatenate((self.ids, new_ids))
        self.points_xyz = np.concatenate((self.points_xyz, points_xyz))
        self.descriptors = (
            descriptors.copy()
            if self.descriptors is None
            else np.concatenate((self.descriptors, descriptors))
        )
        self.last_seen = np.concatenate((self.last_seen, np.full(n, frame_index, dtype=np.int64)))
        return new_ids

    def mark_seen(self, rows: NDArray[np.intp], frame_index: int) -> None:
        """Record that the points at ``rows`` were matched in frame ``frame_index``."""
        self.last_seen[rows] = frame_index

    def rows_of(self, point_ids: IdArray) -> NDArray[np.intp]:
        """Row of each id in the point arrays, -1 for ids no longer in the map."""
        rows = np.searchsorted(self.ids, point_ids)
        rows = np.clip(rows, 0, max(self.ids.size - 1, 0))
        found = self.ids.size > 0
        hit = (self.ids[rows] == point_ids) if found else np.zeros(point_ids.shape, dtype=bool)
        return np.where(hit, rows, -1).astype(np.intp)

    def set_points(self, point_ids: IdArray, points_xyz: Array) -> None:
        """Move the points with ``point_ids`` (still in the map) to ``points_xyz`` (N, 3)."""
        rows = self.rows_of(point_ids)
        keep = rows >= 0
        self.points_xyz[rows[keep]] = points_xyz[keep]

    def add_keyframe(self, keyframe: Keyframe) -> None:
        """Append a keyframe; the oldest leaves the window when it is full."""
        self.keyframes.append(keyframe)

    def replace_keyframe_poses(self, poses: list[Array]) -> None:
        """Give the window's keyframes new poses (same order as :attr:`keyframes`)."""
        updated = [
            Keyframe(kf.frame_index, pose, kf.point_ids, kf.xy_norm, kf.depth_m)
            for kf, pose in zip(self.keyframes, poses, strict=True)
        ]
        self.keyframes.clear()
        self.keyframes.extend(updated)

    def prune(self, protected_rows: NDArray[np.intp]) -> int:
        """Drop the points seen longest ago until the limit holds; ``protected_rows`` stay.

        Returns the number of points removed.
        """
        excess = self.ids.size - self.max_points
        if excess <= 0:
            return 0
        age = self.last_seen.astype(np.float64)
        age[protected_rows] = np.inf
        drop = np.argsort(age, kind="stable")[:excess]
        keep = np.ones(self.ids.size, dtype=bool)
        keep[drop] = False
        self.ids = self.ids[keep]
        self.points_xyz = self.points_xyz[keep]
        if self.descriptors is not None:
            self.descriptors = self.descriptors[keep]
        self.last_seen = self.last_seen[keep]
        return int(excess)
