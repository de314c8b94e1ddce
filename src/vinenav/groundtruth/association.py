"""Which map landmark each observed reflector is: by a predicted pose, or from scratch.

* Tracking: with a recent pose, observations are placed in the map and each takes the nearest
  landmark within a gate (one observation per landmark, the closer one wins).
* Initialisation (no recent pose): every pair of observations is matched against every ordered
  pair of landmarks with the same spacing; each pair gives a pose, which associates the remaining
  observations; the hypotheses explaining the most observations win. A layout with symmetries
  (the thesis' three landmarks on a line 3 m apart) leaves several equally good hypotheses: the
  one nearest a prior pose is taken if a prior is given, otherwise the scan is ambiguous.

All positions are planar, metres, in ``base_link`` (observations) or the map frame (landmarks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.groundtruth.landmark_solver import map_from_body, procrustes_2d

Array = NDArray[np.float64]
Indices = NDArray[np.intp]
_DISTINCT_POSITION_M = 0.3
_DISTINCT_YAW_RAD = 0.2
_PRIOR_METRES_PER_RAD = 1.0
_MARGIN_M = 0.5


@dataclass(frozen=True, eq=False)
class Hypotheses:
    """The outcome of initialisation.

    Attributes:
        matches: (K,) landmark index per observation (−1: none) of the chosen hypothesis, or
            ``None`` when there is no hypothesis or several that cannot be told apart.
        ambiguous: several distinct poses explain the scan equally well and no prior decided.
        spacing_matches: whether any observed spacing matched a map spacing at all.
    """

    matches: Indices | None
    ambiguous: bool
    spacing_matches: bool


def associate_nearest(placed_xy: Array, landmarks_xy: Array, gates_m: Array) -> Indices:
    """Nearest landmark per placed observation within its gate, one observation per landmark.

    Args:
        placed_xy: (K, 2) observations placed in the map frame, metres.
        landmarks_xy: (M, 2) landmark centres, metres.
        gates_m: (K,) largest accepted distance per observation, metres.

    Returns:
        (K,) landmark index per observation, −1 where none is close enough or another
        observation is closer to the same landmark.
    """
    k = placed_xy.shape[0]
    matches = np.full(k, -1, dtype=np.intp)
    if k == 0 or landmarks_xy.shape[0] == 0:
        return matches
    dist = np.linalg.norm(placed_xy[:, None, :] - landmarks_xy[None, :, :], axis=-1)
    nearest = np.argmin(dist, axis=1)
    best = dist[np.arange(k), nearest]
    ok = best <= gates_m
    for index in np.argsort(best):
        if not ok[index]:
            continue
        landmark = nearest[index]
        if np.any(matches == landmark):
            continue
        matches[index] = landmark
    return matches


def initial_hypotheses(
    body_xy: Array,
    landmarks_xy: Array,
    spacing_tolerance_m: float,
    gate_m: float,
    prior: Array | None = None,
    prior_radius_m: float = 2.0,
) -> Hypotheses:
    """Associate observations with no recent pose (see the module docstring).

    Args:
        body_xy: (K, 2) observed centres in ``base_link``, metres (K ≥ 2).
        landmarks_xy: (M, 2) landmark centres in the map frame, metres.
        spacing_tolerance_m: largest difference between an observed and a map spacing, metres.
        gate_m: association gate once a hypothesis' pose is known, metres.
        prior: (3,) a prior pose ``x, y, ψ`` that picks among equally good hypotheses (ψ may be
            NaN: position only): the nearest by ``|Δp| + 1 m/rad · |Δψ|``, if nearer than
            the next by 0.5 m.
        prior_radius_m: a hypothesis farther than this from the prior cannot be picked by it.
    """
    k = body_xy.shape[0]
    obs_dist = np.linalg.norm(body_xy[:, None, :] - body_xy[None, :, :], axis=-1)
    map_dist = np.linalg.norm(landmarks_xy[:, None, :] - landmarks_xy[None, :, :], axis=-1)
    poses: list[Array] = []
    found: list[Indices] = []
    spacing_matches = False
    for i in range(k):
        for j in range(i + 1, k):
            pairs = np.argwhere(np.abs(map_dist - obs_dist[i, j]) <= spacing_tolerance_m)
            pairs = pairs[pairs[:, 0] != pairs[:, 1]]
            spacing_matches = spacing_matches or pairs.size > 0
            for a, b in pairs:
                pose = procrustes_2d(landmarks_xy[[a, b]], body_xy[[i, j]], np.ones(2))
                matches = associate_nearest(
                    map_from_body(pose, body_xy), landmarks_xy, np.full(k, gate_m)
                )
                poses.append(pose)
                found.append(matches)
    if not found:
        return Hypotheses(None, False, spacing_matches)
    counts = np.array([int(np.sum(m >= 0)) for m in found])
    best = [index for index in range(len(found)) if counts[index] == counts.max()]
    distinct = _distinct(best, poses)
    if len(distinct) == 1:
        return Hypotheses(found[distinct[0]], False, True)
    if prior is not None:
        offsets = np.array([np.linalg.norm(poses[index][:2] - prior[:2]) for index in distinct])
        if not np.isnan(prior[2]):
            offsets += _PRIOR_METRES_PER_RAD * np.array(
                [abs(_wrap(poses[index][2] - prior[2])) for index in distinct]
            )
        order = np.argsort(offsets)
        first = order[0]
        if offsets[first] <= prior_radius_m and offsets[order[1]] > offsets[first] + _MARGIN_M:
            return Hypotheses(found[distinct[first]], False, True)
    return Hypotheses(None, True, True)


def _distinct(indices: list[int], poses: list[Array]) -> list[int]:
    """The hypotheses among ``indices`` whose poses differ from all earlier ones."""
    kept: list[int] = []
    for index in indices:
        pose = poses[index]
        if all(
            np.linalg.norm(pose[:2] - poses[other][:2]) > _DISTINCT_POSITION_M
            or abs(_wrap(pose[2] - poses[other][2])) > _DISTINCT_YAW_RAD
            for other in kept
        ):
            kept.append(index)
    return kept


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)
