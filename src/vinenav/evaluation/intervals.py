"""Time intervals of a degraded input, and an estimate's worst error inside them."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vinenav.evaluation.evaluate import EstimateEvaluation


def degraded_intervals(
    stamps_s: NDArray[np.float64], degraded: NDArray[np.bool_], period_s: float
) -> list[list[float]]:
    """Merged ``[start, end]`` intervals (s) of the samples flagged ``degraded`` (each lasting
    one ``period_s``), and of the gaps longer than two periods where no sample came."""
    intervals: list[list[float]] = []
    for k, stamp in enumerate(stamps_s):
        if k > 0 and stamp - stamps_s[k - 1] > 2.0 * period_s:
            intervals.append([float(stamps_s[k - 1]), float(stamp)])
        if degraded[k]:
            intervals.append([float(stamp), float(stamp) + period_s])
    merged: list[list[float]] = []
    for start, end in sorted(intervals):
        if merged and start <= merged[-1][1] + 1e-9:
            merged[-1][1] = max(merged[-1][1], end)
        else:
            merged.append([start, end])
    return merged


def max_error_inside(evaluation: EstimateEvaluation, intervals: list[list[float]]) -> float | None:
    """The largest absolute translation error (m) at a pose inside ``intervals``; ``None`` when
    no associated pose falls inside."""
    stamps = evaluation.ate.stamps_s
    if stamps is None:
        return None
    inside = np.zeros(stamps.size, dtype=bool)
    for start, end in intervals:
        inside |= (stamps >= start) & (stamps <= end)
    return float(evaluation.ate.trans_m[inside].max()) if inside.any() else None
