"""Summary statistics of an error series, as the SLAM community (and evo) reports them."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.errors import EvaluationError


@dataclass(frozen=True)
class Statistics:
    """Statistics of a non-empty error series (units those of the errors).

    ``std`` is the population standard deviation (ddof = 0); ``sse`` the sum of squared errors.
    """

    rmse: float
    mean: float
    median: float
    std: float
    min: float
    max: float
    sse: float
    n: int

    @classmethod
    def of(cls, errors: NDArray[np.float64]) -> Statistics:
        """Compute the statistics of ``errors`` (1-D, finite, at least one value)."""
        values = np.asarray(errors, dtype=np.float64)
        if values.ndim != 1 or values.size == 0:
            raise EvaluationError(f"statistics need a non-empty 1-D series, got {values.shape}")
        squared = np.power(values, 2)
        return cls(
            rmse=math.sqrt(float(np.mean(squared))),
            mean=float(np.mean(values)),
            median=float(np.median(values)),
            std=float(np.std(values)),
            min=float(np.min(values)),
            max=float(np.max(values)),
            sse=float(np.sum(squared)),
            n=int(values.size),
        )

    def as_dict(self) -> dict[str, float | int]:
        """The statistics as a plain ``{name: value}`` mapping (JSON-ready)."""
        return asdict(self)
