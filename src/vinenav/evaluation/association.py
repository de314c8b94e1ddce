"""Pairing the poses of two trajectories by their stamps.

Two modes:

* ``nearest`` (evo's semantics): walk the trajectory with fewer poses and give each pose the pose
  of the other trajectory nearest in time, if it lies within ``t_max_diff``; on an exact tie the
  earlier pose wins. A pose of the longer trajectory may be used more than once.
* ``one_to_one`` (the TUM benchmark's ``associate.py``): among all pairs closer than
  ``t_max_diff``, repeatedly take the closest pair whose poses are both still free.

``t_offset_s`` is added to the estimate's stamps before pairing (estimate time + offset =
reference time).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from vinenav.errors import EvaluationError
from vinenav.types import Trajectory

IndexArray = NDArray[np.intp]


class AssociationMode(StrEnum):
    """How stamps are paired."""

    NEAREST = "nearest"
    ONE_TO_ONE = "one_to_one"


@dataclass(frozen=True)
class Association:
    """Indices of paired poses: ``ref_indices[k]`` goes with ``est_indices[k]``, in time order."""

    ref_indices: IndexArray
    est_indices: IndexArray

    def __len__(self) -> int:
        return int(self.ref_indices.size)


def nearest_indices(
    stamps_a: NDArray[np.float64], stamps_b: NDArray[np.float64], max_diff: float
) -> tuple[IndexArray, IndexArray]:
    """For each stamp of ``a`` the index of the nearest stamp of sorted ``b`` within ``max_diff``.

    Returns the indices into ``a`` that found a partner and those partners in ``b``. When two
    stamps of ``b`` are equally near, the earlier one is chosen.
    """
    if stamps_b.size == 0 or stamps_a.size == 0:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty
    upper = np.searchsorted(stamps_b, stamps_a, side="right")
    upper = np.minimum(upper, stamps_b.size - 1)
    lower = np.maximum(upper - 1, 0)
    diff_upper = stamps_b[upper] - stamps_a
    diff_lower = np.where(upper > 0, stamps_a - stamps_b[lower], np.inf)
    take_upper = (diff_upper <= max_diff) & (diff_upper < diff_lower)
    take_lower = ~take_upper & (diff_lower <= max_diff) & (diff_lower <= diff_upper)
    in_range = (stamps_a >= stamps_b[0] - max_diff) & (stamps_a <= stamps_b[-1] + max_diff)
    chosen = np.where(take_upper, upper, lower)
    ok = (take_upper | take_lower) & in_range
    return np.flatnonzero(ok).astype(np.intp), chosen[ok].astype(np.intp)


def one_to_one_indices(
    stamps_a: NDArray[np.float64], stamps_b: NDArray[np.float64], max_diff: float
) -> tuple[IndexArray, IndexArray]:
    """Greedy closest-first unique pairing of ``a`` and sorted ``b`` with ``|a - b| < max_diff``."""
    lo = np.searchsorted(stamps_b, stamps_a - max_diff, side="left")
    hi = np.searchsorted(stamps_b, stamps_a + max_diff, side="right")
    counts = hi - lo
    cand_a = np.repeat(np.arange(stamps_a.size), counts)
    offsets = np.arange(cand_a.size) - np.repeat(np.cumsum(counts) - counts, counts)
    cand_b = np.repeat(lo, counts) + offsets
    diffs = np.abs(stamps_a[cand_a] - stamps_b[cand_b])
    keep = diffs < max_diff
    cand_a, cand_b, diffs = cand_a[keep], cand_b[keep], diffs[keep]
    order = np.lexsort((cand_b, cand_a, diffs))
    used_a = np.zeros(stamps_a.size, dtype=bool)
    used_b = np.zeros(stamps_b.size, dtype=bool)
    pairs_a: list[int] = []
    pairs_b: list[int] = []
    for ia, ib in zip(cand_a[order].tolist(), cand_b[order].tolist(), strict=True):
        if not used_a[ia] and not used_b[ib]:
            used_a[ia] = used_b[ib] = True
            pairs_a.append(ia)
            pairs_b.append(ib)
    out_a = np.asarray(pairs_a, dtype=np.intp)
    out_b = np.asarray(pairs_b, dtype=np.intp)
    order_a = np.argsort(out_a, kind="stable")
    return out_a[order_a], out_b[order_a]


def associate(
    ref: Trajectory,
    est: Trajectory,
    *,
    t_max_diff: float = 0.01,
    t_offset_s: float = 0.0,
    mode: AssociationMode = AssociationMode.NEAREST,
) -> Association:
    """Pair the poses of ``ref`` and ``est`` by stamp; see the module docstring for the modes.

    Trajectories without stamps (KITTI) are paired pose by pose and must have equal lengths.

    Raises:
        EvaluationError: no pose could be paired, or stamp-less trajectories differ in length.
    """
    if ref.stamps_s is None or est.stamps_s is None:
        if len(ref) != len(est):
            raise EvaluationError(
                f"{_stampless(ref, est)} and the two have different lengths "
                f"({len(ref)} vs {len(est)} poses): they can only be paired pose by pose"
            )
        idx = np.arange(len(ref), dtype=np.intp)
        return Association(idx, idx.copy())
    if t_max_diff < 0.0 or not np.isfinite(t_max_diff):
        raise EvaluationError(f"t_max_diff must be finite and >= 0, got {t_max_diff}")
    # The offset is applied to the side that is searched, as evo does, so that borderline stamps
    # round the same way.
    if mode is AssociationMode.ONE_TO_ONE:
        ref_idx, est_idx = one_to_one_indices(ref.stamps_s, est.stamps_s + t_offset_s, t_max_diff)
    elif len(est) > len(ref):
        ref_idx, est_idx = nearest_indices(ref.stamps_s, est.stamps_s + t_offset_s, t_max_diff)
    else:
        est_idx, ref_idx = nearest_indices(est.stamps_s, ref.stamps_s - t_offset_s, t_max_diff)
    if ref_idx.size == 0:
        where = f"'{est.name}' (time offset {t_offset_s} s) and '{ref.name}'"
        raise EvaluationError(
            _no_pairs_message(ref.stamps_s, est.stamps_s + t_offset_s, t_max_diff, where)
        )
    return Association(ref_idx, est_idx)


def _stampless(ref: Trajectory, est: Trajectory) -> str:
    """Which of the two trajectories has no stamps, in words."""
    if ref.stamps_s is None and est.stamps_s is None:
        return f"'{ref.name}' and '{est.name}' have no stamps"
    without, other = (ref, est) if ref.stamps_s is None else (est, ref)
    return f"'{without.name}' has no stamps (unlike '{other.name}')"


def nearest_gap_s(stamps_a: NDArray[np.float64], stamps_b: NDArray[np.float64]) -> float:
    """The smallest ``|a - b|`` over all stamps of ``a`` and ``b`` (seconds; both sorted)."""
    upper = np.minimum(np.searchsorted(stamps_b, stamps_a), stamps_b.size - 1)
    lower = np.maximum(upper - 1, 0)
    gaps = np.minimum(np.abs(stamps_b[upper] - stamps_a), np.abs(stamps_a - stamps_b[lower]))
    return float(np.min(gaps))


def _no_pairs_message(
    ref_stamps_s: NDArray[np.float64],
    est_stamps_s: NDArray[np.float64],
    t_max_diff: float,
    where: str,
) -> str:
    """Why no pose was paired (estimate stamps already shifted by the offset, seconds): the spans
    do not overlap, or they do but no two stamps are within ``t_max_diff``."""
    gap = nearest_gap_s(ref_stamps_s, est_stamps_s)
    if est_stamps_s[0] > ref_stamps_s[-1] or est_stamps_s[-1] < ref_stamps_s[0]:
        return f"{where} do not overlap in time: the nearest stamps are {gap:.6g} s apart"
    return (
        f"no stamp pairs of {where} within t_max_diff {t_max_diff} s, though their spans "
        f"overlap: the nearest stamps are {gap:.6g} s apart"
    )
