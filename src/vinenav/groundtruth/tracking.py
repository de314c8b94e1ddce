"""Tracking: which map landmark each scan's reflectors are, scan after scan, and the χ² gate.

With a recent pose the reflectors are placed in the map and take the nearest landmark within a
gate (:func:`~vinenav.groundtruth.association.associate_nearest`); otherwise the scan is
initialised from the spacings (:func:`~vinenav.groundtruth.association.initial_hypotheses`).
A closed-form pose carries the tracking to the next scan; mapping on the fly instead solves and
gates each scan as it comes and grows the map with it. The gate: while the χ² of a fit exceeds its
quantile and more than two landmarks remain, the association whose removal leaves the smallest χ²
is dropped (leave-one-out: the largest residual is not always the wrong landmark, the fit spreads
its error).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from functools import cache

import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2 as chi2_distribution

from vinenav.groundtruth.association import associate_nearest, initial_hypotheses
from vinenav.groundtruth.landmark_map import LandmarkMap, OnlineMapper
from vinenav.groundtruth.landmark_solver import (
    MIN_LANDMARKS,
    PoseFit,
    map_from_body,
    placed_covariances,
    procrustes_2d,
    solve_pose,
)
from vinenav.groundtruth.reflectors import ScanReflectors

Array = NDArray[np.float64]
Matches = NDArray[np.intp]
Bodies = list[tuple[Array, Array]]
"""Per scan: the reflectors' centres (K, 2) and covariances (K, 2, 2) in ``base_link``."""
_PRIOR_RADIUS_M = 2.0


class ScanStatus(StrEnum):
    """What became of one scan."""

    OK = "ok"
    NO_REFLECTOR = "no_reflector"
    TOO_FEW = "too_few_landmarks"
    AMBIGUOUS = "ambiguous"
    UNMATCHED = "unmatched"
    REJECTED = "rejected_by_gate"
    ILL_CONDITIONED = "ill_conditioned"


REFINED = frozenset({ScanStatus.OK, ScanStatus.REJECTED, ScanStatus.ILL_CONDITIONED})
"""The outcomes of scans that reached the refinement (two associations or more)."""


@dataclass(frozen=True)
class LocalizerOptions:
    """Association, gating and conditioning limits (SI units).

    Attributes:
        association_gate_m: distance from a landmark within which a placed observation is it.
        spacing_tolerance_m: observed vs map spacing tolerance when initialising.
        max_speed_m_s: robot speed bound that widens the tracking gate with elapsed time.
        max_yaw_rate_rad_s: yaw rate bound that widens it with the observation's range.
        max_track_gap_s: tracking continues from a pose at most this old; else re-initialise.
        chi2_probability: the χ² gate's probability (0.999: one good scan in 1000 rejected).
        max_position_sigma_m: poses whose largest position standard deviation exceeds this are
            gaps (ill-conditioned geometry, e.g. two landmarks seen almost in line).
        mapping_new_landmark_m: on-the-fly mapping starts a landmark this far from all others.
        scanner_sway_sigma_m: horizontal displacement of the scanner from the unmeasured tilt of
            the robot (mount height × tilt σ), 1σ per axis, added to every pose's position
            covariance: common to all landmarks of a scan, no fit can see it.
    """

    association_gate_m: float = 0.3
    spacing_tolerance_m: float = 0.15
    max_speed_m_s: float = 1.5
    max_yaw_rate_rad_s: float = 1.5
    max_track_gap_s: float = 1.0
    chi2_probability: float = 0.999
    max_position_sigma_m: float = 0.05
    mapping_new_landmark_m: float = 0.5
    scanner_sway_sigma_m: float = 0.0


@cache
def chi2_threshold(dof: int, probability: float) -> float:
    """The χ² quantile for ``dof`` degrees of freedom."""
    return float(chi2_distribution.ppf(probability, dof))


@dataclass
class TrackState:
    """The running state of the tracking pass."""

    last_pose: Array | None = None
    last_stamp: float = -np.inf
    first_stamp: float | None = None


@dataclass
class GateCounts:
    """What the χ² gate dropped."""

    rejected: int = 0
    dropped: Counter[str] = field(default_factory=Counter)


def track(
    scans: Sequence[ScanReflectors],
    bodies: Bodies,
    landmarks: LandmarkMap,
    opts: LocalizerOptions,
    prior_pose: Array | None,
) -> tuple[list[ScanStatus | None], list[Matches]]:
    """Associate every scan; ``None`` status: two associations or more, to be refined."""
    status: list[ScanStatus | None] = []
    associations: list[Matches] = []
    state = TrackState()
    for scan, (body_xy, body_covs) in zip(scans, bodies, strict=True):
        outcome, matches = associate_scan(scan, body_xy, landmarks, state, opts, prior_pose)
        associations.append(matches)
        status.append(outcome)
        if outcome is None:
            used = matches >= 0
            ids = matches[used]
            weights = 1.0 / np.trace(body_covs[used], axis1=1, axis2=2)
            state.last_pose = procrustes_2d(landmarks.positions_xy[ids], body_xy[used], weights)
            state.last_stamp = scan.stamp_s
    return status, associations


def track_and_map(
    scans: Sequence[ScanReflectors], bodies: Bodies, mapper: OnlineMapper, opts: LocalizerOptions
) -> tuple[list[ScanStatus | None], list[Matches]]:
    """Associate every scan while mapping: each scan is solved and gated at once, and its
    observations placed with that pose grow the map."""
    status: list[ScanStatus | None] = []
    associations: list[Matches] = []
    state = TrackState()
    gate = GateCounts()
    for scan, (body_xy, body_covs) in zip(scans, bodies, strict=True):
        none = np.full(len(scan), -1, dtype=np.intp)
        if state.last_pose is None and len(mapper.snapshot()) == 0 and len(scan) >= MIN_LANDMARKS:
            # This scan defines the map frame: its pose is the identity.
            mapper.add(body_xy, body_covs, none)
            state.last_pose, state.last_stamp = np.zeros(3), scan.stamp_s
            gates = np.full(len(scan), opts.association_gate_m)
            status.append(None)
            associations.append(associate_nearest(body_xy, mapper.snapshot().positions_xy, gates))
            continue
        landmarks = mapper.snapshot()
        outcome, matches = associate_scan(scan, body_xy, landmarks, state, opts, None)
        status.append(outcome)
        associations.append(matches if outcome is None else none)
        if outcome is not None:
            continue
        fit, used = solve_gated(body_xy, body_covs, landmarks, matches, gate, opts)
        if fit is None:
            continue
        placed = map_from_body(fit.pose, body_xy)
        mapper.add(placed, placed_covariances(fit.pose, fit.cov, body_xy, body_covs), used)
        state.last_pose, state.last_stamp = fit.pose, scan.stamp_s
    return status, associations


def associate_scan(
    scan: ScanReflectors,
    body_xy: Array,
    landmarks: LandmarkMap,
    state: TrackState,
    opts: LocalizerOptions,
    prior_pose: Array | None,
) -> tuple[ScanStatus | None, Matches]:
    """Track from a recent pose, or initialise; a status says why there is no pose to solve."""
    k = body_xy.shape[0]
    none = np.full(k, -1, dtype=np.intp)
    if k == 0:
        return ScanStatus.NO_REFLECTOR, none
    stamp_s = scan.stamp_s
    if state.first_stamp is None:
        state.first_stamp = stamp_s
    elapsed = stamp_s - state.last_stamp
    if state.last_pose is not None and elapsed <= opts.max_track_gap_s:
        ranges = np.linalg.norm(body_xy, axis=1)
        gates = opts.association_gate_m + elapsed * (
            opts.max_speed_m_s + ranges * opts.max_yaw_rate_rad_s
        )
        matches = associate_nearest(
            map_from_body(state.last_pose, body_xy), landmarks.positions_xy, gates
        )
    else:
        if k < MIN_LANDMARKS:
            return ScanStatus.TOO_FEW, none
        since = state.first_stamp if state.last_pose is None else state.last_stamp
        hypotheses = initial_hypotheses(
            body_xy,
            landmarks.positions_xy,
            opts.spacing_tolerance_m,
            opts.association_gate_m,
            state.last_pose if state.last_pose is not None else prior_pose,
            prior_radius_m=_PRIOR_RADIUS_M + opts.max_speed_m_s * (stamp_s - since),
        )
        if hypotheses.matches is None:
            return (ScanStatus.AMBIGUOUS if hypotheses.ambiguous else ScanStatus.UNMATCHED), none
        matches = hypotheses.matches
    if np.sum(matches >= 0) < MIN_LANDMARKS:
        return ScanStatus.TOO_FEW, matches
    return None, matches


def solve_gated(
    body_xy: Array,
    body_covs: Array,
    landmarks: LandmarkMap,
    matches: Matches,
    gate: GateCounts,
    opts: LocalizerOptions,
) -> tuple[PoseFit | None, Matches]:
    """Solve; while the χ² gate fails and more than two landmarks remain, drop the association
    whose removal leaves the smallest χ² (leave-one-out: the largest residual is not always the
    wrong landmark, the fit spreads its error)."""
    matches = matches.copy()
    fit = _fit(body_xy, body_covs, landmarks, matches)
    while fit.chi2 > chi2_threshold(fit.dof, opts.chi2_probability):
        gate.rejected += 1
        used = np.flatnonzero(matches >= 0)
        if used.size <= MIN_LANDMARKS:
            return None, matches
        trials = []
        for drop in used:
            trial = matches.copy()
            trial[drop] = -1
            trials.append((_fit(body_xy, body_covs, landmarks, trial), trial))
        fit, trial = min(trials, key=lambda pair: pair[0].chi2)
        gate.dropped.update(
            landmarks.ids[m] for m, t in zip(matches, trial, strict=True) if m >= 0 and t < 0
        )
        matches = trial
    return fit, matches


def _fit(body_xy: Array, body_covs: Array, landmarks: LandmarkMap, matches: Matches) -> PoseFit:
    used = np.flatnonzero(matches >= 0)
    ids = matches[used]
    return solve_pose(
        landmarks.positions_xy[ids], landmarks.covs[ids], body_xy[used], body_covs[used]
    )
