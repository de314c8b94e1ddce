"""The registration's motion covariance against the scatter of seeded synthetic registrations."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from vinenav.odometry.visual.bundle_adjustment import pose_linearisation, refine_pose
from vinenav.odometry.visual.covariance import motion_covariance

F = 525.0
BASELINE_M = 0.5
PIXEL_SIGMA = 0.7


def _registration(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Motion error ``(x y z roll pitch yaw)`` of one refined pose, and its covariance."""
    points = rng.uniform([-2, -1, 1.5], [2, 1, 4], (120, 3))
    true = np.eye(4)
    true[:3, :3] = Rotation.from_rotvec(rng.normal(0, 0.05, 3)).as_matrix()
    true[:3, 3] = rng.normal(0, 0.1, 3)
    pc = points @ true[:3, :3].T + true[:3, 3]
    xy = pc[:, :2] / pc[:, 2:] + rng.normal(0, PIXEL_SIGMA / F, (120, 2))
    # Depth noise whose disparity residual has the pixels' standard deviation.
    inv_depth = 1.0 / pc[:, 2] + rng.normal(0, PIXEL_SIGMA / (F * BASELINE_M), 120)
    kwargs = {"baseline_m": BASELINE_M, "huber_px": 10.0}
    est = refine_pose(true, points, xy, inv_depth, F, max_iterations=10, **kwargs)
    J, res, w = pose_linearisation(est, points, xy, inv_depth, F, **kwargs)
    cov = motion_covariance(J, res, w, 9999.0)
    dR = est[:3, :3] @ true[:3, :3].T
    d_theta = Rotation.from_matrix(dR).as_rotvec()
    d_t = est[:3, 3] - dR @ true[:3, 3]
    return np.concatenate((d_t, d_theta)), cov


def test_nees_of_the_motion_covariance_is_near_its_dimension():
    rng = np.random.default_rng(11)
    nees = []
    for _ in range(150):
        err, cov = _registration(rng)
        nees.append(float(err @ np.linalg.solve(cov, err)))
    assert 5.0 < np.mean(nees) < 7.5  # chi-square with 6 degrees of freedom: mean 6


def test_too_few_observations_fall_back():
    cov = motion_covariance(np.zeros((3, 3, 6)), np.zeros((3, 3)), np.ones((3, 3)), 9999.0)
    np.testing.assert_array_equal(cov, np.eye(6) * 9999.0)
