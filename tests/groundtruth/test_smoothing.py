"""Smoothing landmark poses with odometry (extended RTS): accuracy gain and consistency."""

from __future__ import annotations

import numpy as np

from vinenav.groundtruth.smoothing import compose, relative_motion, smooth_poses


def test_compose_and_relative_motion_are_inverse():
    rng = np.random.default_rng(0)
    for _ in range(50):
        a = rng.uniform(-5, 5, 3)
        b = rng.uniform(-5, 5, 3)
        b[2] = (b[2] + np.pi) % (2 * np.pi) - np.pi
        np.testing.assert_allclose(compose(a, relative_motion(a, b)), b, atol=1e-12)


def test_smoothing_reduces_the_error_and_stays_consistent():
    rng = np.random.default_rng(5)
    n = 1500
    t = np.arange(n) / 25.0
    truth = np.column_stack((0.5 * t, 2.0 * np.sin(0.1 * t), np.zeros(n)))
    truth[:, 2] = np.arctan2(np.gradient(truth[:, 1]), np.gradient(truth[:, 0]))
    cov = np.diag([0.01**2, 0.01**2, np.radians(0.3) ** 2])
    poses = truth + rng.multivariate_normal(np.zeros(3), cov, n)
    motion_cov = np.diag([0.002**2, 0.002**2, np.radians(0.05) ** 2])
    motions = np.array([relative_motion(truth[k], truth[k + 1]) for k in range(n - 1)])
    motions += rng.multivariate_normal(np.zeros(3), motion_cov, n - 1)
    smoothed, covs = smooth_poses(poses, np.tile(cov, (n, 1, 1)), motions,
                                  np.tile(motion_cov, (n - 1, 1, 1)))  # fmt: skip
    raw = np.sqrt(np.mean(np.sum((poses - truth)[:, :2] ** 2, axis=1)))
    err = smoothed - truth
    err[:, 2] = (err[:, 2] + np.pi) % (2 * np.pi) - np.pi
    rms = np.sqrt(np.mean(np.sum(err[:, :2] ** 2, axis=1)))
    assert rms < 0.5 * raw
    nees = np.einsum("ki,kij,kj->k", err, np.linalg.inv(covs), err)
    assert 2.4 < nees.mean() < 3.6
