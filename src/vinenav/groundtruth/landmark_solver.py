"""Planar robot pose from associated landmarks by weighted least squares, with its covariance.

Unknowns: the pose ``(x, y, ψ)`` of ``base_link`` in the map frame (metres, radians). Data: the
centres ``z_k`` of K reflectors in ``base_link`` (covariance ``C_k``) associated with map landmarks
``m_k`` (covariance ``M_k``). Model: ``m_k = t + R(ψ) z_k``; residual ``r_k = m_k − t − R(ψ) z_k``
with covariance ``Σ_k = R C_k Rᵀ + M_k``. The closed-form weighted 2-D Procrustes solution starts
Gauss-Newton on ``Σ r_kᵀ Σ_k⁻¹ r_k``; the pose covariance is ``(Σ H_kᵀ Σ_k⁻¹ H_k)⁻¹`` with
``H_k = ∂(t + R z_k)/∂(x, y, ψ) = [I | J R z_k]`` (``J`` the 90° rotation).

Two landmarks fix the three unknowns (four equations); one does not — with a single landmark the
pose could lie anywhere on a circle around it, so callers leave a gap rather than invent a pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.geometry import rotation_2d

Array = NDArray[np.float64]
MIN_LANDMARKS = 2
_ITERATIONS = 3
_J = np.array([[0.0, -1.0], [1.0, 0.0]])


@dataclass(frozen=True, eq=False)
class PoseFit:
    """A solved pose.

    Attributes:
        pose: (3,) ``x, y, ψ`` of ``base_link`` in the map frame (m, m, rad; ψ in [−π, π)).
        cov: (3, 3) covariance of ``x, y, ψ`` (m², m·rad, rad²).
        chi2: ``Σ r_kᵀ Σ_k⁻¹ r_k`` at the solution (χ² with ``2K − 3`` degrees of freedom).
        mahalanobis2: (K,) each landmark's own term of ``chi2``.
    """

    pose: Array
    cov: Array
    chi2: float
    mahalanobis2: Array

    @property
    def dof(self) -> int:
        """Degrees of freedom of ``chi2``: two equations per landmark minus three unknowns."""
        return int(2 * self.mahalanobis2.size - 3)


def procrustes_2d(map_xy: Array, body_xy: Array, weights: Array) -> Array:
    """Closed-form ``(x, y, ψ)`` minimising ``Σ w_k |m_k − t − R(ψ) z_k|²`` (needs K ≥ 2)."""
    w = weights / weights.sum()
    m_bar = w @ map_xy
    z_bar = w @ body_xy
    dm = map_xy - m_bar
    dz = body_xy - z_bar
    cross = float(w @ (dm[:, 1] * dz[:, 0] - dm[:, 0] * dz[:, 1]))
    dot = float(w @ (dm[:, 0] * dz[:, 0] + dm[:, 1] * dz[:, 1]))
    yaw = float(np.arctan2(cross, dot))
    t = m_bar - rotation_2d(yaw) @ z_bar
    return np.array([t[0], t[1], yaw])


def solve_pose(
    map_xy: Array,
    map_covs: Array,
    body_xy: Array,
    body_covs: Array,
) -> PoseFit:
    """Weighted least-squares pose from K ≥ 2 associated landmarks.

    Args:
        map_xy: (K, 2) landmark centres in the map frame, metres.
        map_covs: (K, 2, 2) their covariances, m² (zeros for a surveyed map).
        body_xy: (K, 2) the observed centres in ``base_link``, metres.
        body_covs: (K, 2, 2) their covariances in ``base_link``, m².

    Returns:
        The pose, its covariance and the χ² of the fit.

    Raises:
        ValueError: fewer than two landmarks, or shapes that disagree.
    """
    k = map_xy.shape[0]
    if k < MIN_LANDMARKS or body_xy.shape != (k, 2) or map_covs.shape != (k, 2, 2):
        raise ValueError(
            f"solve_pose needs (K>=2, 2) landmarks with matching shapes, got map {map_xy.shape}, "
            f"map_covs {map_covs.shape}, body {body_xy.shape}"
        )
    weights = 1.0 / (np.trace(body_covs, axis1=1, axis2=2) + np.trace(map_covs, axis1=1, axis2=2))
    pose = procrustes_2d(map_xy, body_xy, weights)
    for _ in range(_ITERATIONS):
        residuals, jac, info = _linearise(pose, map_xy, map_covs, body_xy, body_covs)
        normal = np.einsum("kai,kab,kbj->ij", jac, info, jac)
        rhs = np.einsum("kai,kab,kb->i", jac, info, residuals)
        pose = pose + np.linalg.solve(normal, rhs)
        pose[2] = (pose[2] + np.pi) % (2.0 * np.pi) - np.pi
    residuals, jac, info = _linearise(pose, map_xy, map_covs, body_xy, body_covs)
    normal = np.einsum("kai,kab,kbj->ij", jac, info, jac)
    terms = np.einsum("ka,kab,kb->k", residuals, info, residuals)
    return PoseFit(pose, np.linalg.inv(normal), float(terms.sum()), terms)


def _linearise(
    pose: Array, map_xy: Array, map_covs: Array, body_xy: Array, body_covs: Array
) -> tuple[Array, Array, Array]:
    """Residuals (K, 2), Jacobians ``H_k`` (K, 2, 3) and information ``Σ_k⁻¹`` (K, 2, 2)."""
    rot = rotation_2d(float(pose[2]))
    rotated = body_xy @ rot.T
    residuals = map_xy - pose[:2] - rotated
    jac = np.zeros((map_xy.shape[0], 2, 3))
    jac[:, 0, 0] = 1.0
    jac[:, 1, 1] = 1.0
    jac[:, :, 2] = rotated @ _J.T
    cov = rot @ body_covs @ rot.T + map_covs
    return residuals, jac, _inv_2x2(cov)


def _inv_2x2(m: Array) -> Array:
    """Inverse of a stack of 2×2 matrices (K, 2, 2)."""
    det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
    inv = np.empty_like(m)
    inv[:, 0, 0] = m[:, 1, 1]
    inv[:, 1, 1] = m[:, 0, 0]
    inv[:, 0, 1] = -m[:, 0, 1]
    inv[:, 1, 0] = -m[:, 1, 0]
    return np.asarray(inv / det[:, None, None])


def body_from_sensor(sensor_xy: Array, sensor_covs: Array, mount: Array) -> tuple[Array, Array]:
    """Observations moved from the scanner frame to ``base_link``.

    Args:
        sensor_xy: (K, 2) centres in the scanner frame, metres.
        sensor_covs: (K, 2, 2) their covariances, m².
        mount: (3,) planar pose ``x, y, ψ`` of the scanner in ``base_link`` (m, m, rad).
    """
    rot = rotation_2d(float(mount[2]))
    return sensor_xy @ rot.T + mount[:2], rot @ sensor_covs @ rot.T


def map_from_body(pose: Array, body_xy: Array) -> Array:
    """Points (K, 2) of ``base_link`` placed in the map frame by ``pose`` (x, y, ψ)."""
    return np.asarray(body_xy @ rotation_2d(float(pose[2])).T + pose[:2])


def placed_covariances(pose: Array, pose_cov: Array, body_xy: Array, body_covs: Array) -> Array:
    """Covariances (K, 2, 2) of body points placed in the map frame, pose uncertainty included
    (first order: ``R C Rᵀ + H P Hᵀ``)."""
    rot = rotation_2d(float(pose[2]))
    jac = np.zeros((body_xy.shape[0], 2, 3))
    jac[:, 0, 0] = 1.0
    jac[:, 1, 1] = 1.0
    jac[:, :, 2] = body_xy @ rot.T @ _J.T
    return np.asarray(rot @ body_covs @ rot.T + jac @ pose_cov @ np.swapaxes(jac, 1, 2))


def range_offset_terms(batch: PoseBatch, poses: Array, body_rays: Array) -> tuple[float, float]:
    """Information of S solved scans on a range offset ``b`` common to all beams, each scan's
    pose marginalised.

    With the centres corrected to ``z_k − b d_k`` (``d_k`` the unit ray towards reflector k in
    ``base_link``, ``body_rays`` (S, K, 2)), the residuals become ``r_k − H_k δp + j_k b`` with
    ``j_k = R d_k``; per scan the Schur complement of the pose gives
    ``(C − Bᵀ A⁻¹ B) b = g_b + Bᵀ A⁻¹ g_p`` with ``A = Σ HᵀWH``, ``B = Σ HᵀWj``, ``C = Σ jᵀWj``,
    ``g_p = Σ HᵀWr``, ``g_b = −Σ jᵀWr``.

    Returns:
        ``(information, right-hand side)`` (m⁻², m⁻¹) summed over the scans.
    """
    residuals, jac, info = _linearise_batch(poses, batch)
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    j = np.stack(
        (c[:, None] * body_rays[..., 0] - s[:, None] * body_rays[..., 1],
         s[:, None] * body_rays[..., 0] + c[:, None] * body_rays[..., 1]),
        axis=-1,
    )  # fmt: skip
    a = np.einsum("skai,skab,skbj->sij", jac, info, jac)
    b = np.einsum("skai,skab,skb->si", jac, info, j)
    cc = np.einsum("ska,skab,skb->s", j, info, j)
    g_p = np.einsum("skai,skab,skb->si", jac, info, residuals)
    g_b = -np.einsum("ska,skab,skb->s", j, info, residuals)
    a_inv_b = np.linalg.solve(a, b[:, :, None])[:, :, 0]
    information = cc - np.einsum("si,si->s", b, a_inv_b)
    rhs = g_b + np.einsum("si,si->s", a_inv_b, g_p)
    return float(information.sum()), float(rhs.sum())


@dataclass(frozen=True, eq=False)
class PoseBatch:
    """S pose problems padded to K landmarks each (``mask`` tells the real ones).

    Attributes:
        map_xy: (S, K, 2) landmark centres in the map frame, metres.
        map_covs: (S, K, 2, 2) their covariances, m².
        body_xy: (S, K, 2) observed centres in ``base_link``, metres.
        body_covs: (S, K, 2, 2) their covariances, m² (padding: identity).
        mask: (S, K) the entries that are real associations (at least two per problem).
    """

    map_xy: Array
    map_covs: Array
    body_xy: Array
    body_covs: Array
    mask: NDArray[np.bool_]


def solve_pose_batch(batch: PoseBatch, initial: Array) -> tuple[Array, Array, Array]:
    """:func:`solve_pose` for S problems at once, from initial poses (S, 3).

    Returns:
        Poses (S, 3), covariances (S, 3, 3) and each landmark's χ² term (S, K) (0 for padding).
    """
    pose = initial.copy()
    for _ in range(_ITERATIONS):
        residuals, jac, info = _linearise_batch(pose, batch)
        normal = np.einsum("skai,skab,skbj->sij", jac, info, jac)
        rhs = np.einsum("skai,skab,skb->si", jac, info, residuals)
        pose = pose + np.linalg.solve(normal, rhs[:, :, None])[:, :, 0]
        pose[:, 2] = (pose[:, 2] + np.pi) % (2.0 * np.pi) - np.pi
    residuals, jac, info = _linearise_batch(pose, batch)
    normal = np.einsum("skai,skab,skbj->sij", jac, info, jac)
    terms = np.einsum("ska,skab,skb->sk", residuals, info, residuals)
    return pose, np.linalg.inv(normal), terms


def _linearise_batch(pose: Array, batch: PoseBatch) -> tuple[Array, Array, Array]:
    """:func:`_linearise` for a batch; the padding gets zero information."""
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    rot = np.stack((np.stack((c, -s), axis=-1), np.stack((s, c), axis=-1)), axis=-2)
    rotated = np.einsum("sij,skj->ski", rot, batch.body_xy)
    residuals = batch.map_xy - pose[:, None, :2] - rotated
    jac = np.zeros((*batch.mask.shape, 2, 3))
    jac[..., 0, 0] = 1.0
    jac[..., 1, 1] = 1.0
    jac[..., 0, 2] = -rotated[..., 1]
    jac[..., 1, 2] = rotated[..., 0]
    cov = np.einsum("sij,skjl,sml->skim", rot, batch.body_covs, rot) + batch.map_covs
    shape = cov.shape
    info = _inv_2x2(cov.reshape(-1, 2, 2)).reshape(shape) * batch.mask[..., None, None]
    return residuals, jac, info


def procrustes_batch(batch: PoseBatch) -> Array:
    """:func:`procrustes_2d` for a batch (weights ``1/trace`` of the covariances), (S, 3)."""
    trace = np.trace(batch.body_covs, axis1=2, axis2=3) + np.trace(batch.map_covs, axis1=2, axis2=3)
    w = np.where(batch.mask, 1.0 / trace, 0.0)
    w = w / w.sum(axis=1, keepdims=True)
    m_bar = np.einsum("sk,ski->si", w, batch.map_xy)
    z_bar = np.einsum("sk,ski->si", w, batch.body_xy)
    dm = batch.map_xy - m_bar[:, None]
    dz = batch.body_xy - z_bar[:, None]
    cross = np.einsum("sk,sk->s", w, dm[..., 1] * dz[..., 0] - dm[..., 0] * dz[..., 1])
    dot = np.einsum("sk,sk->s", w, dm[..., 0] * dz[..., 0] + dm[..., 1] * dz[..., 1])
    yaw = np.arctan2(cross, dot)
    c, s = np.cos(yaw), np.sin(yaw)
    t = m_bar - np.column_stack(
        (c * z_bar[:, 0] - s * z_bar[:, 1], s * z_bar[:, 0] + c * z_bar[:, 1])
    )
    return np.column_stack((t, yaw))
