"""Small-matrix algebra of the EKF correction with a selector ``H`` (no numpy call overhead).

A measurement of the states ``idx`` (m of the 15) has ``H`` = the rows ``idx`` of the identity, so
``H P = P[idx, :]`` (``Hp``), ``H P Hᵀ = P[idx, idx]`` and ``H x = x[idx]``: no product with ``H``
is ever formed. For m <= 3 the innovation covariance ``S = H P Hᵀ + R`` is inverted, and the
Mahalanobis distance taken, on Python floats (explicit cofactor formulas): a numpy call on a 3x3
array costs more than the arithmetic.

Notation as :mod:`.filter`: ``x``, ``P``, ``H``, ``R``, ``S``, ``K``; ``ν`` the innovation.
"""

from __future__ import annotations

import math

import numpy as np

from vinenav.filter_params import STATE_SIZE
from vinenav.fusion.model import Array

MIN_VARIANCE = 1e-9
"""Measurement variances below this are raised to it (robot_localization's floor)."""
MAX_VARIANCE = 1e12
"""Measurement variances above this are lowered to it: such a component carries no information,
and larger values (1e308) would overflow ``S`` and its inverse."""

SMALL = 3
"""Largest measurement size handled on Python floats (larger ones use numpy/LAPACK)."""

_N = np.arange(STATE_SIZE)
MIRROR_UPPER = np.minimum.outer(_N, _N) * STATE_SIZE + np.maximum.outer(_N, _N)
"""(15, 15) flat indices of entry (min(i, j), max(i, j)): ``A.take(MIRROR_UPPER)`` is ``A`` with
its upper triangle mirrored onto the lower one (exactly symmetric)."""


def is_clean(z: Array, R: Array) -> bool:
    """True when the measurement clean-up would leave ``z`` and ``R`` unchanged.

    That is: every value of ``z`` and ``R`` is finite, ``R`` is exactly symmetric (so that
    ``(R + Rᵀ) / 2 == R`` bit for bit) and its variances lie in [MIN_VARIANCE, MAX_VARIANCE].
    Meant for small measurements (checked on Python floats).
    """
    isfinite = math.isfinite
    for v in z.tolist():
        if not isfinite(v):
            return False
    rows = R.tolist()
    for i, row in enumerate(rows):
        if not MIN_VARIANCE <= row[i] <= MAX_VARIANCE:  # also False for NaN
            return False
        for j in range(i + 1, len(row)):
            if row[j] != rows[j][i] or not isfinite(row[j]):
                return False
    return True


def inverse_spd(S: list[list[float]]) -> list[list[float]] | None:
    """``S⁻¹`` of a symmetric positive definite 1x1, 2x2 or 3x3 ``S`` (nested lists).

    Explicit adjugate / determinant formulas; the result is exactly symmetric. ``None`` when
    the determinant is not a positive finite number (the caller then uses LAPACK).
    """
    m = len(S)
    if m == 1:
        a = S[0][0]
        return [[1.0 / a]] if a > 0.0 and math.isfinite(a) else None
    if m == 2:
        (a, b), (_, d) = S
        det = a * d - b * b
        if not (det > 0.0 and math.isfinite(det)):
            return None
        return [[d / det, -b / det], [-b / det, a / det]]
    (a, b, c), (_, d, e), (_, _, f) = S
    # Cofactors of the symmetric [[a b c] [b d e] [c e f]].
    c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
    c11, c12, c22 = a * f - c * c, b * c - a * e, a * d - b * b
    det = a * c00 + b * c01 + c * c02
    if not (det > 0.0 and math.isfinite(det)):
        return None
    inv = 1.0 / det
    i01, i02, i12 = c01 * inv, c02 * inv, c12 * inv
    return [[c00 * inv, i01, i02], [i01, c11 * inv, i12], [i02, i12, c22 * inv]]


def mahalanobis2(nu: list[float], S_inv: list[list[float]]) -> float:
    """``νᵀ S⁻¹ ν`` on Python floats, for a symmetric 1x1, 2x2 or 3x3 ``S⁻¹``."""
    if len(nu) == 1:
        return nu[0] * nu[0] * S_inv[0][0]
    if len(nu) == 2:
        (a, b), (_, d) = S_inv
        n0, n1 = nu
        return a * n0 * n0 + d * n1 * n1 + 2.0 * b * n0 * n1
    (a, b, c), (_, d, e), (_, _, f) = S_inv
    n0, n1, n2 = nu
    return a * n0 * n0 + d * n1 * n1 + f * n2 * n2 + 2.0 * (b * n0 * n1 + c * n0 * n2 + e * n1 * n2)


def joseph_selector_update(P: Array, Hp: Array, S: Array, Kt: Array) -> Array:
    """The Joseph-form ``P⁺ = (I - K H) P (I - K H)ᵀ + K R Kᵀ`` for a selector ``H``.

    Args:
        P: (15, 15) prior covariance (symmetric).
        Hp: (m, 15) ``H P``, the measured rows of ``P``.
        S: (m, m) ``H P Hᵀ + R`` (symmetric).
        Kt: (m, 15) ``Kᵀ``.

    Expanding the product with ``H P Hᵀ + R = S`` gives ``P - K Hp - (K Hp)ᵀ + K S Kᵀ`` (for any
    ``K``, so the Joseph form's insensitivity to errors in ``K`` is kept). With
    ``N = K (S Kᵀ / 2 - Hp)``, ``N + Nᵀ = K S Kᵀ / 2 - K Hp + K S Kᵀ / 2 - (K Hp)ᵀ`` (S = Sᵀ), so
    ``P⁺ = P + (N + Nᵀ)``: one (15, m) x (m, 15) product instead of the dense form's 15x15 ones,
    and exactly symmetric when ``P`` is (``N + Nᵀ`` is, bit for bit).
    """
    N = Kt.T.dot((0.5 * S).dot(Kt) - Hp)
    out: Array = P + (N + N.T)
    return out


def small_inverse(S: Array) -> Array:
    """Inverse of a small symmetric positive definite matrix (closed form up to 2x2; the UKF's)."""
    m = S.shape[0]
    if m == 1:
        return np.array([[1.0 / float(S[0, 0])]])
    if m == 2:
        a, b, c, d = float(S[0, 0]), float(S[0, 1]), float(S[1, 0]), float(S[1, 1])
        det = a * d - b * c
        return np.array([[d / det, -b / det], [-c / det, a / det]])
    return np.asarray(np.linalg.inv(S), dtype=np.float64)


def inverse_lapack(S: Array) -> Array:
    """``S⁻¹`` by LAPACK (larger measurements, or a 3x3 whose determinant failed)."""
    return np.asarray(np.linalg.inv(S), dtype=np.float64)
