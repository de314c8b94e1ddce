"""The scanner's range offset common to every beam, estimated from localized scans.

A 2-D LiDAR's systematic range error is largely one offset: the simulator draws one per run
(uniform within ±30 mm, the LMS111's bound). Every scan localized with redundancy (two landmarks
or more) carries information on it once its own pose is marginalised
(:func:`~vinenav.groundtruth.landmark_solver.range_offset_terms`); summed over a run it fixes the
offset to a millimetre or better, and :func:`~vinenav.groundtruth.reflectors.with_range_offset`
removes it before the poses are solved again.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.geometry import rotation_2d
from vinenav.groundtruth.landmark_solver import (
    PoseBatch,
    body_from_sensor,
    range_offset_terms,
)
from vinenav.groundtruth.reflectors import ScanReflectors
from vinenav.groundtruth.scan_localizer import ScanPoses

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RangeOffset:
    """A range offset common to every beam, estimated over a run.

    Attributes:
        offset_m: the estimate ``b`` (measured range = true range + b), metres.
        sigma_m: its standard deviation, metres.
        scans: the poses it was estimated from.
    """

    offset_m: float
    sigma_m: float
    scans: int


def estimate_range_offset(
    scans: Sequence[ScanReflectors], result: ScanPoses, mount: Array
) -> RangeOffset | None:
    """The common range offset from the scans of ``result`` localized with redundancy (dof > 0)
    with the associations they used; ``None`` if there is none.

    Args:
        scans: the reflectors ``result`` was solved from (scanner frame).
        result: the poses and the associations they used.
        mount: (3,) planar pose of the scanner in ``base_link`` (m, m, rad).
    """
    rows = np.flatnonzero(result.ok & (result.dof > 0))
    if rows.size == 0:
        return None
    width = int(max(np.sum(result.matches[i] >= 0) for i in rows))
    s = rows.size
    map_xy = np.zeros((s, width, 2))
    map_covs = np.zeros((s, width, 2, 2))
    body_xy = np.zeros((s, width, 2))
    body_covs = np.tile(np.eye(2), (s, width, 1, 1))
    rays = np.zeros((s, width, 2))
    mask = np.zeros((s, width), dtype=bool)
    turn = rotation_2d(float(mount[2]))
    for row, index in enumerate(rows):
        scan, matches = scans[int(index)], result.matches[int(index)]
        used = np.flatnonzero(matches >= 0)
        k = used.size
        centres = scan.centres_xy[used]
        body_xy[row, :k], body_covs[row, :k] = body_from_sensor(
            centres, scan.centre_covs[used], mount
        )
        map_xy[row, :k] = result.landmarks.positions_xy[matches[used]]
        map_covs[row, :k] = result.landmarks.covs[matches[used]]
        rays[row, :k] = (centres / np.linalg.norm(centres, axis=1)[:, None]) @ turn.T
        mask[row, :k] = True
    batch = PoseBatch(map_xy, map_covs, body_xy, body_covs, mask)
    info, rhs = range_offset_terms(batch, result.poses[rows], rays)
    if info <= 0.0:
        return None
    return RangeOffset(rhs / info, float(1.0 / np.sqrt(info)), int(s))
