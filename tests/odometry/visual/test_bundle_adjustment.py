"""Local bundle adjustment and motion-only refinement on seeded synthetic problems."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from vinenav.odometry.visual.bundle_adjustment import (
    BundleProblem,
    MotionPrior,
    _Model,
    bundle_adjust,
    refine_pose,
)

F = 525.0


def _problem(rng: np.random.Generator, k: int = 6, p: int = 300, pixel_noise: float = 0.3):
    points = rng.uniform([-1.5, -1.0, 2.0], [1.5, 1.0, 5.0], (p, 3))
    poses = np.tile(np.eye(4), (k, 1, 1))
    for i in range(1, k):
        poses[i, :3, :3] = Rotation.from_rotvec(rng.normal(0, 0.05, 3)).as_matrix()
        poses[i, :3, 3] = rng.normal(0, 0.15, 3)
    pose_index = np.repeat(np.arange(k), p)
    point_index = np.tile(np.arange(p), k)
    pc = np.einsum("mij,mj->mi", poses[pose_index, :3, :3], points[point_index])
    pc += poses[pose_index, :3, 3]
    xy = pc[:, :2] / pc[:, 2:] + rng.normal(0, pixel_noise / F, (pc.shape[0], 2))
    inv_depth = 1.0 / (pc[:, 2] * (1.0 + rng.normal(0, 0.005, pc.shape[0])))
    return poses, points, pose_index, point_index, xy, inv_depth


def test_bundle_adjustment_recovers_perturbed_poses_and_points():
    rng = np.random.default_rng(0)
    poses, points, pi, qi, xy, inv = _problem(rng)
    start = poses.copy()
    for i in range(1, poses.shape[0]):
        start[i, :3, :3] = (
            Rotation.from_rotvec(rng.normal(0, 0.01, 3)).as_matrix() @ start[i, :3, :3]
        )
        start[i, :3, 3] += rng.normal(0, 0.03, 3)
    noisy_points = points + rng.normal(0, 0.03, points.shape)
    problem = BundleProblem(start, noisy_points, pi, qi, xy, inv)
    result = bundle_adjust(problem, F, baseline_m=0.5, huber_px=2.0, max_iterations=15)
    before = np.abs(start[:, :3, 3] - poses[:, :3, 3]).max()
    after = np.abs(result.T_cam_odom[:, :3, 3] - poses[:, :3, 3]).max()
    assert before > 0.02 and after < 0.003
    assert np.median(np.linalg.norm(result.points_xyz - points, axis=1)) < 0.005
    assert result.final_cost < 0.05 * result.initial_cost
    np.testing.assert_array_equal(problem.T_cam_odom, start)  # inputs untouched
    np.testing.assert_array_equal(result.T_cam_odom[0], start[0])  # gauge pose held


def test_fixing_the_past_moves_only_the_newest_pose():
    rng = np.random.default_rng(1)
    poses, points, pi, qi, xy, inv = _problem(rng, k=4)
    start = poses.copy()
    start[-1, :3, 3] += [0.02, -0.01, 0.03]
    problem = BundleProblem(start, points, pi, qi, xy, inv)
    result = bundle_adjust(problem, F, baseline_m=0.5, huber_px=2.0, max_iterations=10, n_fixed=3)
    np.testing.assert_array_equal(result.T_cam_odom[:3], start[:3])
    assert np.linalg.norm(result.T_cam_odom[-1, :3, 3] - poses[-1, :3, 3]) < 0.002


def test_motion_only_refinement_with_outliers():
    rng = np.random.default_rng(4)
    points = rng.uniform([-2, -1, 1.5], [2, 1, 4], (250, 3))
    true = np.eye(4)
    true[:3, :3] = Rotation.from_rotvec([0.02, -0.05, 0.01]).as_matrix()
    true[:3, 3] = [0.05, -0.02, 0.1]
    pc = points @ true[:3, :3].T + true[:3, 3]
    xy = pc[:, :2] / pc[:, 2:] + rng.normal(0, 0.5 / F, (250, 2))
    xy[:20] += 30.0 / F  # gross outliers, handled by the Huber loss
    guess = true.copy()
    guess[:3, 3] += [0.03, 0.02, -0.04]
    refined = refine_pose(
        guess, points, xy, 1.0 / pc[:, 2], F, baseline_m=0.5, huber_px=2.0, max_iterations=15
    )
    assert np.linalg.norm(refined[:3, 3] - true[:3, 3]) < 0.003
    angle = Rotation.from_matrix(refined[:3, :3] @ true[:3, :3].T).magnitude()
    assert angle < np.deg2rad(0.1)


def test_analytic_jacobians_equal_finite_differences():
    rng = np.random.default_rng(4)
    poses, points, pi, qi, xy, inv = _problem(rng, k=3, p=40)
    inv[::3] = np.nan  # some observations without depth
    problem = BundleProblem(poses, points, pi, qi, xy, inv)
    model = _Model(problem, F, 0.5)
    R, t = poses[:, :3, :3], poses[:, :3, 3]
    pc = model.camera_points(R, t, points)
    J_pose, J_point = model.jacobians(pc, R)
    base = model.residuals(pc)
    h = 1e-7
    for j in range(6):
        step = np.zeros(6)
        step[j] = h
        dR = Rotation.from_rotvec(step[:3]).as_matrix()
        R_h = dR @ R
        t_h = np.einsum("ij,nj->ni", dR, t) + step[3:]
        numeric = (model.residuals(model.camera_points(R_h, t_h, points)) - base) / h
        np.testing.assert_allclose(J_pose[:, :, j], numeric, rtol=1e-4, atol=1e-3)
    for j in range(3):
        moved = points.copy()
        moved[:, j] += h
        numeric = (model.residuals(model.camera_points(R, t, moved)) - base) / h
        np.testing.assert_allclose(J_point[:, :, j], numeric, rtol=1e-4, atol=1e-3)


def _weak_problem(rng: np.random.Generator):
    """A pose seen through 30 points with 3 px of noise: weakly determined."""
    points = rng.uniform([-2, -1, 1.5], [2, 1, 4], (30, 3))
    true = np.eye(4)
    true[:3, :3] = Rotation.from_rotvec([0.01, -0.03, 0.005]).as_matrix()
    true[:3, 3] = [0.02, -0.01, 0.03]
    pc = points @ true[:3, :3].T + true[:3, 3]
    xy = pc[:, :2] / pc[:, 2:] + rng.normal(0, 3.0 / F, (30, 2))
    return true, points, xy, np.full(30, np.nan)


def test_motion_prior_at_the_truth_pulls_a_weak_pose_towards_it():
    errors = {"free": [], "prior": []}
    for seed in range(5):
        true, points, xy, inv_depth = _weak_problem(np.random.default_rng(seed))
        kwargs = {"baseline_m": 0.5, "huber_px": 2.0, "max_iterations": 10}
        free = refine_pose(true, points, xy, inv_depth, F, **kwargs)
        prior = MotionPrior(true, 1e-3, 1e-3)
        held = refine_pose(true, points, xy, inv_depth, F, prior=prior, **kwargs)
        errors["free"].append(np.linalg.norm(free[:3, 3] - true[:3, 3]))
        errors["prior"].append(np.linalg.norm(held[:3, 3] - true[:3, 3]))
    assert np.mean(errors["prior"]) < 0.3 * np.mean(errors["free"])


def test_a_loose_motion_prior_leaves_a_well_observed_pose_alone():
    rng = np.random.default_rng(2)
    points = rng.uniform([-2, -1, 1.5], [2, 1, 4], (250, 3))
    true = np.eye(4)
    true[:3, 3] = [0.05, -0.02, 0.1]
    pc = points @ true[:3, :3].T + true[:3, 3]
    xy = pc[:, :2] / pc[:, 2:] + rng.normal(0, 0.5 / F, (250, 2))
    wrong = true.copy()
    wrong[:3, 3] += [0.05, 0.0, 0.0]
    kwargs = {"baseline_m": 0.5, "huber_px": 2.0, "max_iterations": 15}
    free = refine_pose(true, points, xy, 1.0 / pc[:, 2], F, **kwargs)
    loose = MotionPrior(wrong, 1.0, 1.0)
    held = refine_pose(true, points, xy, 1.0 / pc[:, 2], F, prior=loose, **kwargs)
    assert np.linalg.norm(held[:3, 3] - free[:3, 3]) < 1e-4
    # A tight prior 5 cm away wins over the data, as it must.
    tight = refine_pose(
        true, points, xy, 1.0 / pc[:, 2], F, prior=MotionPrior(wrong, 1e-5, 1e-5), **kwargs
    )
    assert np.linalg.norm(tight[:3, 3] - wrong[:3, 3]) < 2e-3


def test_bundle_adjustment_prior_holds_the_newest_pose():
    rng = np.random.default_rng(5)
    poses, points, pi, qi, xy, inv_depth = _problem(rng, k=3, p=40, pixel_noise=2.0)
    start = poses.copy()
    start[-1, :3, 3] += [0.02, -0.02, 0.01]
    problem = BundleProblem(start, points, pi, qi, xy, inv_depth)
    kwargs = {"baseline_m": 0.5, "huber_px": 2.0, "max_iterations": 10, "n_fixed": 2}
    held = bundle_adjust(problem, F, prior=MotionPrior(start[-1], 1e-6, 1e-6), **kwargs)
    assert np.linalg.norm(held.T_cam_odom[-1, :3, 3] - start[-1, :3, 3]) < 1e-4
    # Without the prior the same data move it most of the way back to the truth.
    free = bundle_adjust(problem, F, **kwargs)
    offset = np.linalg.norm(start[-1, :3, 3] - poses[-1, :3, 3])
    assert np.linalg.norm(free.T_cam_odom[-1, :3, 3] - poses[-1, :3, 3]) < 0.5 * offset
