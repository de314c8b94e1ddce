"""Guided matching of map points to the keypoints of a new frame.

Map points are projected with the predicted pose; a keypoint may only match a map point whose
prediction falls within ``window_px`` of it. Candidate pairs come from two k-d trees, their
descriptor distances are computed pair by pair (Hamming for binary descriptors, L2 for SIFT), and
each keypoint keeps its nearest candidate when it passes the nearest-neighbour distance ratio
(NNDR) test against the second nearest (or is the only candidate) and, for binary descriptors,
stays under ``max_distance`` bits. A map point claimed by several keypoints keeps only the
closest descriptor.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True, eq=False)
class Matches:
    """Pairs (keypoint row, map-point row) and their descriptor distances."""

    feature_rows: IntArray
    map_rows: IntArray
    distances: Array

    def __len__(self) -> int:
        return int(self.feature_rows.size)


def _empty() -> Matches:
    return Matches(np.zeros(0, np.intp), np.zeros(0, np.intp), np.zeros(0))


def _as_words(descriptors: NDArray[Any]) -> NDArray[np.uint64]:
    """Binary descriptors (N, 8k) uint8 seen as (N, k) uint64 words (no copy when contiguous)."""
    return np.ascontiguousarray(descriptors).view(np.uint64)


def window_pairs(query_uv: Array, train_uv: Array, radius: float) -> tuple[IntArray, IntArray]:
    """All pairs ``(i, j)`` with ``‖query_uv[i] − train_uv[j]‖ ≤ radius`` (pixels)."""
    if query_uv.shape[0] == 0 or train_uv.shape[0] == 0:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    pairs = cKDTree(query_uv).sparse_distance_matrix(
        cKDTree(train_uv), radius, output_type="ndarray"
    )
    return pairs["i"].astype(np.intp), pairs["j"].astype(np.intp)


def descriptor_distances(a: NDArray[Any], b: NDArray[Any], binary: bool) -> Array:
    """Row-wise distances of two descriptor arrays (M, D): Hamming bits or L2."""
    if binary:
        x = np.bitwise_xor(np.ascontiguousarray(a), np.ascontiguousarray(b))
        if x.shape[1] % 8 == 0:
            x = x.view(np.uint64)  # 8 bytes per popcount
        bits = np.bitwise_count(x)
        if bits.shape[1] > 8:
            return np.asarray(bits.sum(axis=1, dtype=np.int64), dtype=np.float64)
        total = bits[:, 0].astype(np.float64)
        for column in range(1, bits.shape[1]):  # faster than a reduction over a short axis
            total += bits[:, column]
        return np.asarray(total, dtype=np.float64)
    diff = a.astype(np.float32) - b.astype(np.float32)
    return np.asarray(np.sqrt(np.einsum("ij,ij->i", diff, diff)), dtype=np.float64)


def sorted_triples(
    a: NDArray[np.int64], b: NDArray[np.int64], c: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Non-negative integer triples sorted by ``a``, then ``b``, then ``c``: one sort of the
    three packed into an int64 when their bits fit, a lexicographic sort otherwise."""
    bits = [max(int(v.max()).bit_length(), 1) for v in (a, b, c)]
    if sum(bits) > 62:
        order = np.lexsort((c, b, a))
        return a[order], b[order], c[order]
    shift_b, shift_a = bits[2], bits[1] + bits[2]
    packed = np.sort((a << shift_a) | (b << shift_b) | c)
    return (
        packed >> shift_a,
        (packed >> shift_b) & ((1 << bits[1]) - 1),
        packed & ((1 << bits[2]) - 1),
    )


def guided_matches(
    feature_uv: Array,
    feature_descriptors: NDArray[Any],
    predicted_uv: Array,
    candidate_rows: IntArray,
    map_descriptors: NDArray[Any],
    *,
    binary: bool,
    window_px: float,
    nndr: float,
    max_distance: float | None,
) -> Matches:
    """Match keypoints (N, 2) to the candidate map points predicted at ``predicted_uv`` (C, 2).

    ``candidate_rows`` (C,) are the rows of those points in ``map_descriptors``.
    """
    q, c = window_pairs(feature_uv, predicted_uv, window_px)
    if q.size == 0:
        return _empty()
    if binary and feature_descriptors.shape[1] % 8 == 0:
        # Gather 8-byte words instead of single bytes.
        feature_descriptors = _as_words(feature_descriptors)
        map_descriptors = _as_words(map_descriptors)
    dist = descriptor_distances(
        np.take(feature_descriptors, q, axis=0),
        np.take(map_descriptors, candidate_rows[c], axis=0),
        binary,
    )
    # Group by keypoint, nearest candidate first: one sort of (keypoint, distance, candidate)
    # packed into an integer (distances are whole bits for binary descriptors; L2 distances are
    # ranked first, which keeps their order).
    if binary:
        rank = dist.astype(np.int64)
    else:
        order = np.argsort(dist, kind="stable")
        rank = np.empty(dist.size, dtype=np.int64)
        rank[order] = np.arange(dist.size)
    q, rank_sorted, c = sorted_triples(q.astype(np.int64), rank, c.astype(np.int64))
    c = c.astype(np.intp)
    dist = rank_sorted.astype(np.float64) if binary else dist[order][rank_sorted]
    first = np.ones(q.size, dtype=bool)
    first[1:] = q[1:] != q[:-1]
    starts = np.flatnonzero(first)
    counts = np.diff(np.append(starts, q.size))
    best = dist[starts]
    second = np.where(counts > 1, dist[np.minimum(starts + 1, q.size - 1)], np.inf)
    keep = best < nndr * second
    if max_distance is not None:
        keep &= best <= max_distance
    f = q[starts][keep].astype(np.intp)
    m = c[starts][keep]
    d = best[keep]
    if f.size == 0:
        return _empty()
    # One keypoint per map point: the closest descriptor wins.
    by_point = np.lexsort((d, m))
    unique = np.ones(by_point.size, dtype=bool)
    unique[1:] = m[by_point][1:] != m[by_point][:-1]
    chosen = by_point[unique]
    return Matches(f[chosen], candidate_rows[m[chosen]], d[chosen])
