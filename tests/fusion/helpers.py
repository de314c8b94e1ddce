"""Small builders shared by the fusion tests."""

from __future__ import annotations

import numpy as np

from vinenav.fusion.filter import Measurement


def meas(stamp, values, variances, indices, threshold=np.inf, sensor="s0_pose"):
    """A measurement of ``indices`` with a diagonal covariance."""
    idx = np.asarray(indices, dtype=np.intp)
    return Measurement(
        stamp,
        idx,
        np.asarray(values, dtype=float),
        np.diag(np.asarray(variances, dtype=float)),
        threshold,
        sensor,
    )


def eye_cov(n, value):
    return np.eye(n) * value
