"""Local bundle adjustment over a window of keyframes: robust Levenberg-Marquardt with a Schur
complement on the points.

Unknowns: the camera poses ``T_cam_odom`` of the window (the oldest ones are held fixed, which fixes
the gauge) and the map points (odometry frame, metres). Each observation gives two reprojection
residuals ``f · (x/z − x_obs, y/z − y_obs)`` in pixels (undistorted normalised coordinates scaled
by the mean focal length ``f``) and, where the depth image measured the point, a disparity residual
``f · b · (1/z − 1/z_obs)`` with a virtual stereo baseline ``b`` (the usual RGB-D form), all under a
Huber loss applied by iteratively reweighted least squares.

Pose updates are left perturbations ``R = exp(δθ) R₀``, ``t = exp(δθ) t₀ + δt``; the Jacobian is
analytic. The normal equations ``(H + λ diag H) δ = −g`` are reduced to the poses by eliminating
the 3x3 point blocks (``S = H_pp − H_px H_xx⁻¹ H_xp``), so one iteration costs a few milliseconds
for ten keyframes and a thousand points. ``scipy.optimize.least_squares`` (``trf`` with ``lsmr``
on the sparse Jacobian) was tried first: within ten evaluations it moved the points but left the
poses where they started, because ``lsmr`` solves these ill-conditioned systems too loosely.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.spatial.transform import Rotation

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]
MIN_DEPTH_M = 1e-3


@dataclass(frozen=True, eq=False)
class BundleProblem:
    """Observations of a window.

    Attributes:
        T_cam_odom: (K, 4, 4) initial poses (odometry to camera); pose 0 is held fixed.
        points_xyz: (P, 3) initial points in the odometry frame, metres.
        pose_index: (M,) which pose made each observation.
        point_index: (M,) which point it observed.
        xy_norm: (M, 2) undistorted normalised coordinates observed.
        inv_depth: (M,) inverse of the measured depth, 1/m (NaN where unknown).
    """

    T_cam_odom: Array
    points_xyz: Array
    pose_index: IntArray
    point_index: IntArray
    xy_norm: Array
    inv_depth: Array


@dataclass(frozen=True, eq=False)
class BundleResult:
    """Optimised poses ``T_cam_odom`` (K, 4, 4) and points (P, 3), with the robust cost
    (pixels²) before and after and the number of iterations taken."""

    T_cam_odom: Array
    points_xyz: Array
    initial_cost: float
    final_cost: float
    iterations: int


@dataclass(frozen=True, eq=False)
class MotionPrior:
    """A Gaussian prior on one pose: the predicted ``T_cam_odom`` (4, 4) with isotropic
    standard deviations of the rotation (rad) and of the translation (m) about it.

    Its residual is the left error ``T · T̂⁻¹ = [exp(e_θ), e_t]`` divided by the deviations, so
    one standard deviation weighs as much as one pixel of reprojection residual.
    """

    T_cam_odom: Array
    sigma_rad: float
    sigma_m: float

    @property
    def scale(self) -> Array:
        """(6,) inverse standard deviations of ``(e_θ, e_t)``."""
        return np.array([1.0 / self.sigma_rad] * 3 + [1.0 / self.sigma_m] * 3)

    def residual(self, R: Array, t: Array) -> Array:
        """(6,) scaled residual of the pose ``(R, t)`` (odometry to camera)."""
        dR = R @ self.T_cam_odom[:3, :3].T
        # OpenCV's Rodrigues: the same rotation vector as scipy's, two orders of magnitude faster
        # for one matrix (this runs several times per frame).
        e_theta = cv2.Rodrigues(dR)[0].ravel()
        e_t = t - dR @ self.T_cam_odom[:3, 3]
        return np.asarray(np.concatenate((e_theta, e_t)) * self.scale, dtype=np.float64)

    def normal_terms(self, R: Array, t: Array) -> tuple[Array, Array, float]:
        """Gauss-Newton terms ``(JᵀJ, Jᵀr)`` in the left perturbation of the pose and the cost
        ``rᵀr``; the Jacobian is taken as ``diag(scale)``, exact at the prediction."""
        r = self.residual(R, t)
        return np.diag(self.scale**2), self.scale * r, float(r @ r)


class _Model:
    """Residuals and per-observation Jacobians of one :class:`BundleProblem`."""

    def __init__(self, problem: BundleProblem, focal_px: float, baseline_m: float) -> None:
        self.p = problem
        self.f = focal_px
        self.fb = focal_px * baseline_m
        self.has_depth = np.isfinite(problem.inv_depth)
        m = problem.point_index.size
        # Sums over the observations of each point, as one sparse product.
        self.point_sum = csr_matrix(
            (np.ones(m), (problem.point_index, np.arange(m))),
            shape=(problem.points_xyz.shape[0], m),
        )
        self.inv_depth = np.where(self.has_depth, problem.inv_depth, 0.0)

    def camera_points(self, R: Array, t: Array, points: Array) -> Array:
        """Every observed point in its observing camera's frame (M, 3)."""
        pi, qi = self.p.pose_index, self.p.point_index
        return np.asarray((R[pi] @ points[qi][:, :, None])[:, :, 0] + t[pi], dtype=np.float64)

    def residuals(self, pc: Array) -> Array:
        """(M, 3) residuals in pixels (the third is 0 without a depth measurement)."""
        z = np.maximum(pc[:, 2], MIN_DEPTH_M)
        res = np.empty((pc.shape[0], 3))
        res[:, 0] = self.f * (pc[:, 0] / z - self.p.xy_norm[:, 0])
        res[:, 1] = self.f * (pc[:, 1] / z - self.p.xy_norm[:, 1])
        res[:, 2] = np.where(self.has_depth, self.fb * (1.0 / z - self.inv_depth), 0.0)
        return res

    def jacobians(self, pc: Array, R: Array) -> tuple[Array, Array]:
        """Per observation: d residual / d pose perturbation (M, 3, 6) and / d point (M, 3, 3)."""
        m = pc.shape[0]
        x, y = pc[:, 0], pc[:, 1]
        f, inv_z = self.f, 1.0 / np.maximum(pc[:, 2], MIN_DEPTH_M)
        xn, yn = x * inv_z, y * inv_z
        fb_z2 = np.where(self.has_depth, self.fb * inv_z * inv_z, 0.0)
        # d residual / d pc, rows u, v, disparity.
        d_pc = np.zeros((m, 3, 3))
        d_pc[:, 0, 0] = d_pc[:, 1, 1] = f * inv_z
        d_pc[:, 0, 2] = -f * xn * inv_z
        d_pc[:, 1, 2] = -f * yn * inv_z
        d_pc[:, 2, 2] = -fb_z2
        # d pc / d δθ = −[pc]×, written out; d pc / d δt = I; d pc / d p = R.
        d_pose = np.empty((m, 3, 6))
        d_pose[:, 0, 0] = -f * xn * yn
        d_pose[:, 0, 1] = f * (1.0 + xn * xn)
        d_pose[:, 0, 2] = -f * yn
        d_pose[:, 1, 0] = -f * (1.0 + yn * yn)
        d_pose[:, 1, 1] = f * xn * yn
        d_pose[:, 1, 2] = f * xn
        d_pose[:, 2, 0] = -fb_z2 * y
        d_pose[:, 2, 1] = fb_z2 * x
        d_pose[:, 2, 2] = 0.0
        d_pose[:, :, 3:] = d_pc
        d_point = d_pc @ R[self.p.pose_index]
        return d_pose, d_point


def _huber(res: Array, delta: float) -> tuple[float, Array]:
    """Robust cost ``Σ ρ(r)`` and IRLS weights of residuals (any shape)."""
    a = np.abs(res)
    inside = a <= delta
    cost = float(np.sum(np.where(inside, a * a, 2.0 * delta * a - delta * delta)))
    weights = np.where(inside, 1.0, delta / np.maximum(a, 1e-12))
    return cost, weights


def _apply(
    R: Array, t: Array, points: Array, d_poses: Array, d_points: Array, n_fixed: int
) -> tuple[Array, Array, Array]:
    """Poses and points moved by a step (the first ``n_fixed`` poses stay)."""
    dR = Rotation.from_rotvec(d_poses[:, :3]).as_matrix()
    R_new, t_new = R.copy(), t.copy()
    R_new[n_fixed:] = dR @ R[n_fixed:]
    t_new[n_fixed:] = np.einsum("nij,nj->ni", dR, t[n_fixed:]) + d_poses[:, 3:]
    return R_new, t_new, points + d_points


def _step(
    model: _Model,
    J_pose: Array,
    J_point: Array,
    res: Array,
    w: Array,
    n_poses: int,
    n_fixed: int,
    lam: float,
    prior_terms: tuple[Array, Array] | None = None,
) -> tuple[Array, Array]:
    """Solve the damped normal equations by the Schur complement; returns (pose, point) steps
    for the free poses (those after the first ``n_fixed``) and every point. ``prior_terms``
    (``JᵀJ`` (6, 6), ``Jᵀr`` (6,)) of a prior on the newest pose are added to its block."""
    pi, qi = model.p.pose_index, model.p.point_index
    n_points = model.p.points_xyz.shape[0]
    k = n_poses - n_fixed
    Jw_pose_t = np.swapaxes(J_pose * w[:, :, None], 1, 2)  # (M, 6, 3)
    Jw_point_t = np.swapaxes(J_point * w[:, :, None], 1, 2)  # (M, 3, 3)
    H_xx = (model.point_sum @ (Jw_point_t @ J_point).reshape(-1, 9)).reshape(n_points, 3, 3)
    g_x = model.point_sum @ (Jw_point_t @ res[:, :, None])[:, :, 0]
    free = pi >= n_fixed
    fk = pi[free] - n_fixed
    H_pp = np.zeros((k, 6, 6))
    np.add.at(H_pp, fk, Jw_pose_t[free] @ J_pose[free])
    g_p = np.zeros((k, 6))
    np.add.at(g_p, fk, (Jw_pose_t[free] @ res[free][:, :, None])[:, :, 0])
    if prior_terms is not None and k > 0:
        H_pp[-1] += prior_terms[0]
        g_p[-1] += prior_terms[1]
    H_px = np.zeros((k, n_points, 6, 3))
    H_px[fk, qi[free]] = Jw_pose_t[free] @ J_point[free]  # one observation per (pose, point)
    # Levenberg-Marquardt damping on the diagonals, then invert the 3x3 point blocks.
    eye3, eye6 = np.eye(3)[None], np.eye(6)[None]
    H_xx = H_xx + (lam * np.einsum("pii->pi", H_xx) + 1e-9)[:, :, None] * eye3
    inv_xx = np.linalg.inv(H_xx)
    H_pp = H_pp + (lam * np.einsum("kii->ki", H_pp) + 1e-9)[:, :, None] * eye6
    # Flatten to (6k, 3P): rows pose parameters, columns point parameters.
    B = H_px.transpose(0, 2, 1, 3).reshape(6 * k, 3 * n_points)
    Y = (H_px @ inv_xx[None]).transpose(0, 2, 1, 3).reshape(6 * k, 3 * n_points)
    S = -(Y @ B.T)
    for i in range(k):
        S[6 * i : 6 * i + 6, 6 * i : 6 * i + 6] += H_pp[i]
    rhs = -g_p.ravel() + Y @ g_x.ravel()
    d_pose = np.linalg.solve(S, rhs)
    coupling = (B.T @ d_pose).reshape(n_points, 3)
    d_point = -(inv_xx @ (g_x + coupling)[:, :, None])[:, :, 0]
    return np.asarray(d_pose.reshape(k, 6), dtype=np.float64), np.asarray(d_point, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class _Evaluation:
    """One linearisation point: camera-frame points (M, 3), residuals (M, 3), robust cost and
    IRLS weights."""

    pc: Array
    res: Array
    cost: float
    weights: Array


def _evaluation(model: _Model, pc: Array, huber_px: float) -> _Evaluation:
    res = model.residuals(pc)
    cost, weights = _huber(res, huber_px)
    return _Evaluation(pc, res, cost, weights)


def _levenberg_marquardt(
    state: tuple[Array, ...],
    evaluate: Callable[[tuple[Array, ...]], _Evaluation],
    propose: Callable[[tuple[Array, ...], _Evaluation, float], tuple[Array, ...]],
    max_iterations: int,
) -> tuple[tuple[Array, ...], float, float, int]:
    """Damped Gauss-Newton on ``state``: ``propose(state, evaluation, λ)`` gives a step's result,
    kept when its robust cost is lower (λ / 3), else λ · 8; stops after ``max_iterations`` steps
    (rejected ones included) or when a step gains less than 1e-6 of the cost. Returns the state,
    the initial and final costs and the number of steps."""
    current = evaluate(state)
    initial = current.cost
    lam = 1e-4
    iterations = 0
    while iterations < max_iterations:
        iterations += 1
        candidate = propose(state, current, lam)
        trial = evaluate(candidate)
        if trial.cost < current.cost:
            converged = current.cost - trial.cost < 1e-6 * current.cost
            state, current = candidate, trial
            lam = max(lam / 3.0, 1e-9)
            if converged:
                break
        else:
            lam *= 8.0
    return state, initial, current.cost, iterations


def bundle_adjust(
    problem: BundleProblem,
    focal_px: float,
    *,
    baseline_m: float,
    huber_px: float,
    max_iterations: int,
    n_fixed: int = 1,
    prior: MotionPrior | None = None,
) -> BundleResult:
    """Minimise the Huber-robust reprojection and disparity residuals of ``problem``.

    The first ``n_fixed`` poses (at least one) are held; ``n_fixed = K - 1`` adjusts only the
    newest pose with the points, as RTAB-Map's odometry does. ``prior`` adds a Gaussian prior
    on the newest pose. Returns new poses and points; the inputs are left untouched. With
    nothing free the problem comes back unchanged.
    """
    model = _Model(problem, focal_px, baseline_m)
    n_poses = problem.T_cam_odom.shape[0]
    n_fixed = max(n_fixed, 1)

    def evaluate(state: tuple[Array, ...]) -> _Evaluation:
        R, t, points = state
        ev = _evaluation(model, model.camera_points(R, t, points), huber_px)
        if prior is None:
            return ev
        prior_cost = prior.normal_terms(R[-1], t[-1])[2]
        return _Evaluation(ev.pc, ev.res, ev.cost + prior_cost, ev.weights)

    def propose(state: tuple[Array, ...], ev: _Evaluation, lam: float) -> tuple[Array, ...]:
        R, t, points = state
        J_pose, J_point = model.jacobians(ev.pc, R)
        terms = None if prior is None else prior.normal_terms(R[-1], t[-1])[:2]
        d_pose, d_point = _step(
            model, J_pose, J_point, ev.res, ev.weights, n_poses, n_fixed, lam, terms
        )
        return _apply(R, t, points, d_pose, d_point, n_fixed)

    start = (
        problem.T_cam_odom[:, :3, :3].copy(),
        problem.T_cam_odom[:, :3, 3].copy(),
        problem.points_xyz.copy(),
    )
    steps = max_iterations if n_poses > n_fixed else 0
    (R, t, points), initial, cost, iterations = _levenberg_marquardt(
        start, evaluate, propose, steps
    )
    poses = np.tile(np.eye(4), (n_poses, 1, 1))
    poses[:, :3, :3] = R
    poses[:, :3, 3] = t
    return BundleResult(poses, points, initial, cost, iterations)


def pose_linearisation(
    T_cam_odom: Array,
    points_xyz: Array,
    xy_norm: Array,
    inv_depth: Array,
    focal_px: float,
    *,
    baseline_m: float,
    huber_px: float,
) -> tuple[Array, Array, Array]:
    """The motion-only problem of :func:`refine_pose` linearised at ``T_cam_odom`` (4, 4): per
    observation the Jacobian of its three residuals in the pose perturbation (N, 3, 6), the
    residuals in pixels (N, 3) and their Huber IRLS weights (N, 3)."""
    n = points_xyz.shape[0]
    problem = BundleProblem(
        T_cam_odom[None], points_xyz, np.zeros(n, np.intp), np.arange(n), xy_norm, inv_depth
    )
    model = _Model(problem, focal_px, baseline_m)
    R = T_cam_odom[:3, :3]
    ev = _evaluation(model, points_xyz @ R.T + T_cam_odom[:3, 3], huber_px)
    J, _unused = model.jacobians(ev.pc, R[None])
    return J, ev.res, ev.weights


def refine_pose(
    T_cam_odom: Array,
    points_xyz: Array,
    xy_norm: Array,
    inv_depth: Array,
    focal_px: float,
    *,
    baseline_m: float,
    huber_px: float,
    max_iterations: int,
    prior: MotionPrior | None = None,
) -> Array:
    """Motion-only adjustment: the pose ``T_cam_odom`` (4, 4) that minimises the robust
    reprojection and disparity residuals of fixed points (N, 3) observed at ``xy_norm`` (N, 2)
    with measured inverse depths ``inv_depth`` (N,) (NaN where unknown), plus the ``prior``'s
    residual when one is given. Returns a new pose."""
    n = points_xyz.shape[0]
    problem = BundleProblem(
        T_cam_odom[None], points_xyz, np.zeros(n, np.intp), np.arange(n), xy_norm, inv_depth
    )
    model = _Model(problem, focal_px, baseline_m)

    def evaluate(state: tuple[Array, ...]) -> _Evaluation:
        R, t = state
        ev = _evaluation(model, points_xyz @ R.T + t, huber_px)
        if prior is None:
            return ev
        return _Evaluation(ev.pc, ev.res, ev.cost + prior.normal_terms(R, t)[2], ev.weights)

    def propose(state: tuple[Array, ...], ev: _Evaluation, lam: float) -> tuple[Array, ...]:
        R, t = state
        J, _unused = model.jacobians(ev.pc, R[None])
        J_rows = J.reshape(-1, 6)
        Jw_rows = J_rows * ev.weights.reshape(-1, 1)
        H = Jw_rows.T @ J_rows
        g = Jw_rows.T @ ev.res.reshape(-1)
        if prior is not None:
            H_prior, g_prior, _cost = prior.normal_terms(R, t)
            H, g = H + H_prior, g + g_prior
        step = np.linalg.solve(H + np.diag(lam * np.diag(H) + 1e-9), -g)
        dR = Rotation.from_rotvec(step[:3]).as_matrix()
        return dR @ R, dR @ t + step[3:]

    start = (T_cam_odom[:3, :3].copy(), T_cam_odom[:3, 3].copy())
    (R, t), _initial, _cost, _steps = _levenberg_marquardt(start, evaluate, propose, max_iterations)
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = R, t
    return out
