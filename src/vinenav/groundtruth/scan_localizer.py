"""The default ground-truth method: every scan localized against a landmark map.

Two passes. Tracking, in time order (:mod:`vinenav.groundtruth.tracking`): the reflectors'
centres are moved to ``base_link`` through the scanner's mount and associated with the map.
Refinement, all scans at once: the weighted least-squares pose and
covariance of every scan with two associations or more
(:func:`~vinenav.groundtruth.landmark_solver.solve_pose_batch`); where the χ² gate fails, the
association whose removal leaves the smallest χ² is dropped, one at a time, while more than two
remain. A scan yields a pose only with at least two landmarks that pass the gate and a position
standard deviation within bound; every other scan is a gap with its reason — a pose is never
invented.

Without a map the landmarks are mapped on the fly while tracking (:class:`~vinenav.groundtruth.
landmark_map.OnlineMapper`, each scan solved and gated as it comes): the first scan seeing two
reflectors defines the map frame (``base_link`` there); the refinement then uses the final map.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.groundtruth.landmark_map import LandmarkMap, OnlineMapper
from vinenav.groundtruth.landmark_solver import (
    PoseBatch,
    PoseFit,
    body_from_sensor,
    procrustes_batch,
    solve_pose_batch,
)
from vinenav.groundtruth.reflectors import ScanReflectors
from vinenav.groundtruth.tracking import (
    REFINED,
    Bodies,
    GateCounts,
    LocalizerOptions,
    ScanStatus,
    chi2_threshold,
    solve_gated,
    track,
    track_and_map,
)

Array = NDArray[np.float64]
Matches = NDArray[np.intp]


@dataclass(frozen=True, eq=False)
class ScanPoses:
    """Per-scan outcome of :func:`localize_scans` (N scans).

    Attributes:
        stamps_s: (N,) scan stamps, seconds.
        status: the outcome per scan.
        poses: (N, 3) ``x, y, ψ`` of ``base_link`` in the map frame (NaN for gaps).
        covs: (N, 3, 3) pose covariances (NaN for gaps).
        reflector_counts: (N,) reflectors extracted per scan.
        landmark_counts: (N,) landmarks used in the pose (0 for gaps).
        chi2: (N,) χ² of the fit (NaN for gaps); ``dof`` its degrees of freedom.
        dof: (N,) ``2K − 3`` (0 for gaps).
        landmark_scans: landmark id → number of scans whose pose used it.
        rejected_associations: associations dropped by the χ² gate.
        landmark_rejections: landmark id → scans in which the gate dropped it.
        landmarks: the map used (the final one when mapped on the fly).
        mapped_on_the_fly: whether ``landmarks`` was built from the scans.
        associations: per scan, the landmark index of each reflector after tracking (−1: none).
        matches: per scan, the landmark index of each reflector used in its pose (−1: not used).
    """

    stamps_s: Array
    status: tuple[ScanStatus, ...]
    poses: Array
    covs: Array
    reflector_counts: NDArray[np.int64]
    landmark_counts: NDArray[np.int64]
    chi2: Array
    dof: NDArray[np.int64]
    landmark_scans: dict[str, int]
    rejected_associations: int
    landmark_rejections: dict[str, int]
    landmarks: LandmarkMap
    mapped_on_the_fly: bool
    associations: tuple[Matches, ...]
    matches: tuple[Matches, ...]

    @property
    def ok(self) -> NDArray[np.bool_]:
        """(N,) scans that have a pose."""
        return np.array([s is ScanStatus.OK for s in self.status], dtype=bool)


def localize_scans(
    scans: Sequence[ScanReflectors],
    mount: Array,
    landmark_map: LandmarkMap | None,
    options: LocalizerOptions | None = None,
    prior_pose: Array | None = None,
    mapping_radius_m: float = 0.05,
) -> ScanPoses:
    """Localize ``base_link`` at every scan.

    Args:
        scans: reflectors per scan (scanner frame), in time order.
        mount: (3,) planar pose ``x, y, ψ`` of the scanner in ``base_link`` (m, m, rad).
        landmark_map: the map; ``None`` maps the landmarks on the fly.
        options: gates and limits.
        prior_pose: (3,) rough pose at the first scan (map frame; ψ may be NaN), used only to
            choose among hypotheses a symmetric layout cannot tell apart.
        mapping_radius_m: landmark radius recorded in an on-the-fly map, metres.
    """
    opts = options or LocalizerOptions()
    bodies = _bodies(scans, mount)
    if landmark_map is None:
        mapper = OnlineMapper(mapping_radius_m, opts.mapping_new_landmark_m)
        status, associations = track_and_map(scans, bodies, mapper, opts)
        landmarks = mapper.snapshot()
    else:
        landmarks = landmark_map
        status, associations = track(scans, bodies, landmarks, opts, prior_pose)
    return _refine(scans, bodies, landmarks, status, associations, opts, landmark_map is None)


def relocalize(
    scans: Sequence[ScanReflectors],
    mount: Array,
    previous: ScanPoses,
    options: LocalizerOptions | None = None,
) -> ScanPoses:
    """The refinement again on new centres of the same reflectors (e.g. after removing a range
    offset), keeping the associations of ``previous``."""
    bodies = _bodies(scans, mount)
    status: list[ScanStatus | None] = [None if s in REFINED else s for s in previous.status]
    return _refine(
        scans,
        bodies,
        previous.landmarks,
        status,
        list(previous.associations),
        options or LocalizerOptions(),
        previous.mapped_on_the_fly,
    )


def _refine(
    scans: Sequence[ScanReflectors],
    bodies: Bodies,
    landmarks: LandmarkMap,
    pending: list[ScanStatus | None],
    associations: list[Matches],
    opts: LocalizerOptions,
    mapped: bool,
) -> ScanPoses:
    """Weighted least squares for every scan with a ``None`` status, all at once; gating."""
    n = len(scans)
    poses = np.full((n, 3), np.nan)
    covs = np.full((n, 3, 3), np.nan)
    chi2 = np.full(n, np.nan)
    dof = np.zeros(n, dtype=np.int64)
    used = [np.full(len(scan), -1, dtype=np.intp) for scan in scans]
    status = list(pending)
    gate = GateCounts()
    sway = np.diag([opts.scanner_sway_sigma_m**2] * 2 + [0.0])
    rows = [index for index, s in enumerate(pending) if s is None]
    if rows:
        batch = _batch(rows, bodies, landmarks, associations)
        fit_poses, fit_covs, terms = solve_pose_batch(batch, procrustes_batch(batch))
        counts = batch.mask.sum(axis=1)
        fit_dof = 2 * counts - 3
        limits = np.array([chi2_threshold(int(d), opts.chi2_probability) for d in fit_dof])
        for row, index in enumerate(rows):
            matches = associations[index]
            fit: PoseFit | None = PoseFit(
                fit_poses[row], fit_covs[row], float(terms[row].sum()), terms[row, : counts[row]]
            )
            if float(terms[row].sum()) > limits[row]:
                body_xy, body_covs = bodies[index]
                fit, matches = solve_gated(body_xy, body_covs, landmarks, matches, gate, opts)
            if fit is None:
                status[index] = ScanStatus.REJECTED
                continue
            if np.sqrt(np.linalg.eigvalsh(fit.cov[:2, :2])[-1]) > opts.max_position_sigma_m:
                status[index] = ScanStatus.ILL_CONDITIONED
                continue
            status[index] = ScanStatus.OK
            poses[index], covs[index] = fit.pose, fit.cov + sway
            chi2[index], dof[index] = fit.chi2, fit.dof
            used[index] = matches
    seen = Counter(
        landmarks.ids[m]
        for index in range(n)
        if status[index] is ScanStatus.OK
        for m in used[index]
        if m >= 0
    )
    return ScanPoses(
        stamps_s=np.array([scan.stamp_s for scan in scans], dtype=np.float64),
        status=tuple(s if s is not None else ScanStatus.REJECTED for s in status),
        poses=poses,
        covs=covs,
        reflector_counts=np.array([len(scan) for scan in scans], dtype=np.int64),
        landmark_counts=np.array([int(np.sum(m >= 0)) for m in used], dtype=np.int64),
        chi2=chi2,
        dof=dof,
        landmark_scans=dict(sorted(seen.items())),
        rejected_associations=gate.rejected,
        landmark_rejections=dict(sorted(gate.dropped.items())),
        landmarks=landmarks,
        mapped_on_the_fly=mapped,
        associations=tuple(associations),
        matches=tuple(used),
    )


def _bodies(scans: Sequence[ScanReflectors], mount: Array) -> Bodies:
    """Every scan's reflectors moved to ``base_link`` (one transform for all scans)."""
    if not scans:
        return []
    body_xy, body_covs = body_from_sensor(
        np.concatenate([scan.centres_xy for scan in scans]),
        np.concatenate([scan.centre_covs for scan in scans]),
        mount,
    )
    splits = np.cumsum([len(scan) for scan in scans])[:-1]
    return list(zip(np.split(body_xy, splits), np.split(body_covs, splits), strict=True))


def _batch(
    rows: list[int], bodies: Bodies, landmarks: LandmarkMap, associations: list[Matches]
) -> PoseBatch:
    """The padded problems of the scans ``rows`` (filled by fancy indexing, no loop)."""
    matches = np.concatenate([associations[index] for index in rows])
    sizes = np.array([associations[index].size for index in rows])
    row_of = np.repeat(np.arange(len(rows)), sizes)
    used = matches >= 0
    # Slot of each used association in its row: its rank among the used ones of that row.
    ranks = np.cumsum(used) - 1
    first = np.concatenate(([0], np.cumsum(np.bincount(row_of[used], minlength=len(rows)))))
    slot = ranks - first[row_of]
    width = int(np.max(slot[used])) + 1
    s = len(rows)
    ids = matches[used]
    r, k = row_of[used], slot[used]
    map_xy = np.zeros((s, width, 2))
    map_covs = np.zeros((s, width, 2, 2))
    body_xy = np.zeros((s, width, 2))
    body_covs = np.tile(np.eye(2), (s, width, 1, 1))
    mask = np.zeros((s, width), dtype=bool)
    map_xy[r, k] = landmarks.positions_xy[ids]
    map_covs[r, k] = landmarks.covs[ids]
    body_xy[r, k] = np.concatenate([bodies[index][0] for index in rows])[used]
    body_covs[r, k] = np.concatenate([bodies[index][1] for index in rows])[used]
    mask[r, k] = True
    return PoseBatch(map_xy, map_covs, body_xy, body_covs, mask)
