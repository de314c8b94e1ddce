"""The thesis' published equations (eq. 5.3) and their integration over scans."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.groundtruth.scans import THESIS_LANDMARKS, laser_pose, ray_trace, world
from vinenav.groundtruth.landmark_map import LandmarkMap
from vinenav.groundtruth.reflectors import ReflectorOptions, ScanReflectors, extract_reflectors
from vinenav.groundtruth.scan_localizer import localize_scans
from vinenav.groundtruth.thesis_method import (
    THESIS_ASSUMPTIONS,
    solve_step,
    thesis_from_sensor,
    thesis_trajectory,
)

MOUNT = np.array([0.35, 0.0, 0.0])


def eq_5_3(theta: float, c: float, a: np.ndarray) -> np.ndarray:
    """b = A a with A the 4×4 matrix printed as eq. 5.3 (homogeneous, z = 0)."""
    A = np.array(
        [
            [math.cos(theta), -math.sin(theta), 0.0, 0.0],
            [math.sin(theta), math.cos(theta), 0.0, c],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    return (A @ np.array([a[0], a[1], 0.0, 1.0]))[:2]


@pytest.mark.parametrize(
    ("theta", "c", "a"),
    [
        (0.05, 0.016, (-0.8, 3.0)),  # 0.4 m/s at 25 Hz, a small turn, landmark ahead-right
        (-0.2, 0.5, (1.2, 2.0)),
        (0.3, -0.4, (-2.0, -1.0)),  # behind-left, driving the other way
        (1.0e-4, 0.1, (3.0, 0.5)),
    ],
)
def test_equations_reproduce_a_known_rotation_and_translation(theta, c, a):
    a = np.array(a)
    b = eq_5_3(theta, c, a)
    solved = solve_step(a, b, theta_hint_rad=theta + 0.01)
    assert solved is not None
    assert solved[0] == pytest.approx(theta, abs=1e-12)
    assert solved[1] == pytest.approx(c, abs=1e-12)
    # The other root of r cos(θ + φ) = b_x fits the same two equations too.
    phi = math.atan2(a[1], a[0])
    other = -2.0 * phi - theta
    np.testing.assert_allclose(eq_5_3(other, solve_step(a, b, other)[1], a), b, atol=1e-12)


def test_no_real_root_is_reported():
    assert solve_step(np.array([1.0, 0.0]), np.array([1.5, 0.0])) is None


def test_thesis_axes_put_forward_on_y():
    np.testing.assert_allclose(thesis_from_sensor(np.array([2.0, 0.5])), [-0.5, 2.0])


def point_scans(base_poses: np.ndarray, landmark: np.ndarray) -> list[ScanReflectors]:
    """Scans that see one point landmark exactly (nearest beam = the point)."""
    out = []
    for k, pose in enumerate(base_poses):
        lp = laser_pose(pose, MOUNT)
        c, s = math.cos(lp[2]), math.sin(lp[2])
        xy = (landmark - lp[:2]) @ np.array([[c, -s], [s, c]])
        out.append(
            ScanReflectors(
                0.04 * k,
                "laser",
                xy[None],
                np.eye(2)[None] * 1e-4,
                xy[None],
                np.array([np.linalg.norm(xy)]),
                np.array([5]),
            )
        )
    return out


def test_straight_drive_is_integrated_exactly_where_the_model_holds():
    # Pure forward motion: the published model (rotation + translation along the heading) is
    # exact, so the integrated positions are too.
    truth = np.column_stack((np.linspace(3.0, 9.0, 200), np.zeros(200), np.zeros(200)))
    result = thesis_trajectory(point_scans(truth, np.array([12.0, -0.8])), MOUNT, truth[0])
    np.testing.assert_allclose(result.poses, truth, atol=1e-9)
    np.testing.assert_allclose(result.cs_m[1:], -6.0 / 199, atol=1e-12)  # c < 0 driving forward
    assert result.no_root == result.no_match == 0 and result.broken_at_s is None
    assert len(result.assumptions) == len(THESIS_ASSUMPTIONS) >= 5


def test_turning_breaks_the_no_sideways_motion_assumption():
    # While turning, the laser (0.35 m ahead of base_link) also moves sideways: the published
    # model cannot represent it and the integrated error grows with every step.
    yaw = np.linspace(0.0, 0.5, 100)
    truth = np.column_stack((3.0 + 2.0 * np.sin(yaw), 2.0 - 2.0 * np.cos(yaw), yaw))
    result = thesis_trajectory(point_scans(truth, np.array([12.0, -0.8])), MOUNT, truth[0])
    error = np.linalg.norm(result.poses[:, :2] - truth[:, :2], axis=1)
    assert error[-1] > 0.05 and error[-1] > error[50] > error[10]


def test_thesis_method_is_worse_than_least_squares_on_the_same_scans():
    """Ray-traced thesis drive (noise-free): the nearest beam is not a fixed point of the
    cylinder, so even exact scans give the thesis method an error; least squares is exact."""
    n = 113  # 4.5 m at 1 m/s, 25 Hz
    x = np.linspace(3.0, 7.5, n)
    truth = np.column_stack((x, 0.1 * np.sin(x), np.arctan(0.1 * np.cos(x))))
    centres, radii, inten = world(THESIS_LANDMARKS, 0.05)
    scans = [
        ray_trace(laser_pose(p, MOUNT), centres, radii, inten, stamp_s=0.04 * k)
        for k, p in enumerate(truth)
    ]
    refl = extract_reflectors(
        scans, ReflectorOptions(radius_m=0.05, range_sigma_m=1e-6, range_bias_sigma_m=0.0)
    )
    ids = ("a", "b", "c")
    lm = LandmarkMap(ids, THESIS_LANDMARKS, np.full(3, 0.05), np.zeros((3, 2, 2)))
    lsq = localize_scans(refl, MOUNT, lm, prior_pose=truth[0])
    thesis = thesis_trajectory(refl, MOUNT, truth[0])
    lsq_err = np.linalg.norm(lsq.poses[lsq.ok, :2] - truth[lsq.ok, :2], axis=1)
    ok = np.isfinite(thesis.poses[:, 0])
    thesis_err = np.linalg.norm(thesis.poses[ok, :2] - truth[ok, :2], axis=1)
    assert lsq.ok.all() and lsq_err.max() < 1e-6
    # (Where the nearest post's equations have no real root — |b_x| > |a| when its nearest beam
    # jumps across it — the next post serves: three are in view, every scan gets a position.)
    assert ok.all()
    # The nearest beam meets a 5 cm post up to a radius away from its centre, so the thesis'
    # positions are off by the order of the radius (measured: rmse 0.042 m, max 0.088 m) where
    # least squares on the same scans is exact.
    radius = 0.05
    thesis_rmse = float(np.sqrt(np.mean(thesis_err**2)))
    assert 0.2 * radius < thesis_rmse < 3 * radius
    assert thesis_err.max() < 4 * radius
