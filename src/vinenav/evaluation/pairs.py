"""Choosing the pose pairs over which relative errors are measured (evo's pair selection).

Deltas are in frames, metres of path length, or radians/degrees of accumulated rotation. In the
*consecutive* mode a pair ends where the accumulated quantity first reaches ``delta`` and the next
pair starts there (starting from index 0); in the *all-pairs* mode every pose starts a pair whose
quantity is closest to ``delta``, kept if within ``rel_tol · delta``.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from vinenav import geometry
from vinenav.errors import EvaluationError
from vinenav.types import Trajectory

PairArray = NDArray[np.intp]


class DeltaUnit(StrEnum):
    """Unit of an RPE delta."""

    FRAMES = "f"
    METRES = "m"
    RADIANS = "rad"
    DEGREES = "deg"


def _as_pairs(
    starts: list[int] | NDArray[np.intp], ends: list[int] | NDArray[np.intp]
) -> PairArray:
    return np.column_stack(
        (np.asarray(starts, dtype=np.intp), np.asarray(ends, dtype=np.intp))
    ).reshape(-1, 2)


def pairs_by_frames(n: int, delta: int, *, all_pairs: bool = False) -> PairArray:
    """Pairs ``(i, i + delta)``: every ``i`` (all pairs) or ``i = 0, delta, 2·delta, …``."""
    if delta < 1:
        raise EvaluationError(f"a delta in frames must be an integer >= 1, got {delta}")
    starts = np.arange(0, n - delta, 1 if all_pairs else delta, dtype=np.intp)
    return _as_pairs(starts, starts + delta)


def pairs_by_accumulation(steps: NDArray[np.float64], delta: float) -> PairArray:
    """Consecutive pairs over per-step increments ``steps`` (length N-1) accumulated to ``delta``.

    The running sum restarts from zero at each pair end and is accumulated in order, as a plain
    loop would. Pair ends are found from one global cumulative sum; where that sum lies so close
    to ``delta`` that its rounding could differ from the restarted sum's, the end is recomputed
    with the restarted sum itself, so the result is exactly the loop's.
    """
    total = np.concatenate(([0.0], np.cumsum(steps)))
    n_poses = total.size
    nxt = np.searchsorted(total, total + delta, side="left").tolist()
    cumulative = total.tolist()
    margin = 1e-9 * (1.0 + abs(cumulative[-1]) + delta)
    starts: list[int] = []
    ends: list[int] = []
    start = 0
    while start < n_poses - 1:
        estimate = nxt[start]
        base = cumulative[start]
        end: int | None = estimate
        if estimate >= n_poses:
            reachable = cumulative[-1] - base > delta - margin
            end = _exact_end(steps, start, delta, n_poses - 1) if reachable else None
        elif (
            cumulative[estimate] - base - delta < margin
            or delta - (cumulative[estimate - 1] - base) < margin
        ):
            end = _exact_end(steps, start, delta, estimate)
        if end is None:
            break
        starts.append(start)
        ends.append(end)
        start = end
    return _as_pairs(starts, ends)


def _exact_end(steps: NDArray[np.float64], start: int, delta: float, hint: int) -> int | None:
    """The pose where the sum of ``steps[start:]``, accumulated from zero in order, reaches delta.

    The search window starts at the pose ``hint`` (the cumulative-sum estimate) and widens only
    if the restarted sum has not reached ``delta`` there.
    """
    stop = min(steps.size, max(hint + 2, start + 1))
    while True:
        hits = np.flatnonzero(np.cumsum(steps[start:stop]) >= delta)
        if hits.size:
            return start + int(hits[0]) + 1
        if stop >= steps.size:
            return None
        stop = min(steps.size, start + 2 * (stop - start))


def pairs_by_path_all(distances_m: NDArray[np.float64], delta: float, tol: float) -> PairArray:
    """For each start ``i`` the end ``j > i`` whose path length from ``i`` is closest to ``delta``.

    Ties go to the earliest such ``j``; pairs off by more than ``tol`` metres are dropped.
    """
    n = distances_m.size
    if n < 2:
        return _as_pairs([], [])
    starts = np.arange(n - 1, dtype=np.intp)
    first = np.searchsorted(distances_m, distances_m[starts] + delta, side="left")
    best = np.full(starts.size, -1, dtype=np.intp)
    best_err = np.full(starts.size, np.inf)
    for shift in (-2, -1, 0, 1):
        cand = np.clip(first + shift, starts + 1, n - 1)
        # The earliest pose with the same path length (stationary stretches form plateaus).
        cand = np.maximum(np.searchsorted(distances_m, distances_m[cand], side="left"), starts + 1)
        err = np.abs((distances_m[cand] - distances_m[starts]) - delta)
        better = (err < best_err) | ((err == best_err) & (cand < best))
        best = np.where(better, cand, best)
        best_err = np.where(better, err, best_err)
    keep = best_err <= tol
    return _as_pairs(starts[keep], best[keep])


def pairs_by_angle_all(rotations: NDArray[np.float64], delta_rad: float, tol: float) -> PairArray:
    """All pairs ``(i, j > i)`` whose direct relative rotation angle is within ``tol`` of delta.

    Quadratic in the number of poses: meant for short trajectories.
    """
    starts: list[int] = []
    ends: list[int] = []
    n = rotations.shape[0]
    for i in range(n - 1):
        rel = np.swapaxes(rotations[i], -1, -2)[None] @ rotations[i + 1 :]
        angles = geometry.rotation_angles(rel)
        js = np.flatnonzero(np.abs(angles - delta_rad) <= tol) + i + 1
        starts.extend([i] * js.size)
        ends.extend(js.tolist())
    return _as_pairs(starts, ends)


def select_pairs(
    traj: Trajectory,
    delta: float,
    unit: DeltaUnit,
    *,
    all_pairs: bool = False,
    rel_tol: float = 0.1,
) -> PairArray:
    """Index pairs ``(i, j)`` of ``traj`` separated by ``delta`` in ``unit``.

    Raises:
        EvaluationError: a non-positive or non-integer frame delta, an angle outside [0, π], or no
            pair found (the trajectory is shorter than ``delta``).
    """
    if not np.isfinite(delta) or delta <= 0.0:
        raise EvaluationError(f"delta must be a positive number, got {delta}")
    n = len(traj)
    if unit is DeltaUnit.FRAMES:
        if float(delta) != int(delta):
            raise EvaluationError(f"a delta in frames must be an integer, got {delta}")
        pairs = pairs_by_frames(n, int(delta), all_pairs=all_pairs)
    elif unit is DeltaUnit.METRES:
        if all_pairs:
            pairs = pairs_by_path_all(traj.distances_m, delta, delta * rel_tol)
        else:
            steps = np.linalg.norm(np.diff(traj.positions_xyz, axis=0), axis=1)
            pairs = pairs_by_accumulation(steps, delta)
    else:
        delta_rad = float(np.deg2rad(delta)) if unit is DeltaUnit.DEGREES else float(delta)
        if delta_rad > np.pi:
            raise EvaluationError(
                f"an angle delta must lie in [0, 180] deg, got {delta} {unit.value}"
            )
        rotations = traj.rotations
        if all_pairs:
            pairs = pairs_by_angle_all(rotations, delta_rad, delta_rad * rel_tol)
        else:
            steps = geometry.rotation_angles(np.swapaxes(rotations[:-1], -1, -2) @ rotations[1:])
            pairs = pairs_by_accumulation(steps, delta_rad)
    if pairs.shape[0] == 0:
        raise EvaluationError(
            f"delta {delta} {unit.value} selects no pose pair on '{traj.name}' "
            f"({n} poses, {traj.length_m:.3f} m): use a smaller delta"
        )
    return pairs
