"""The online rolling-shutter readout estimate on synthetic observations with a known readout."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.odometry.visual.scene import CAMERA, HEIGHT
from vinenav.odometry.visual.features import Features
from vinenav.odometry.visual.frame_points import FramePoints, unrolled
from vinenav.odometry.visual.rolling_shutter import (
    ReadoutEstimator,
    readout_derivative,
    readout_evidence,
)

TRUE_READOUT = 0.5


def _observations(rng: np.random.Generator, omega: np.ndarray, readout: float):
    """Map points (odometry = camera frame at the middle row) and what a rolling shutter with
    ``readout`` sees of them while the camera turns by ``omega`` per frame interval."""
    points = rng.uniform([-1.5, -1.0, 1.5], [1.5, 1.0, 4.0], (300, 3))
    rays = points / points[:, 2:3]
    v = CAMERA.pixels_from_normalized(rays[:, :2])[:, 1]
    for _ in range(3):  # the row a ray lands on depends on the row's own time
        s = (v / HEIGHT - 0.5) * readout
        seen = Rotation.from_rotvec(-s[:, None] * omega[None, :]).apply(rays)
        xy = seen[:, :2] / seen[:, 2:3]
        v = CAMERA.pixels_from_normalized(xy)[:, 1]
    uv = CAMERA.pixels_from_normalized(xy)
    n = points.shape[0]
    features = Features(uv, np.zeros((n, 32), np.uint8), np.ones(n))
    depth = points[:, 2]
    data = FramePoints(
        features, xy, depth, np.column_stack((xy * depth[:, None], depth)), uv, HEIGHT
    )
    return points, data


@pytest.mark.parametrize("start", [0.0, 0.3])
def test_one_turning_frame_recovers_the_readout(start):
    omega = np.array([0.03, -0.04, 0.01])  # rad per frame interval: a fast hand-held turn
    points, data = _observations(np.random.default_rng(1), omega, TRUE_READOUT)
    R_step = Rotation.from_rotvec(omega).as_matrix()
    used = unrolled(data, CAMERA, start, R_step)
    step, information = readout_evidence(
        np.eye(4),
        points,
        used.xy_norm,
        1.0 / used.depth_m,
        readout_derivative(used, R_step),
        CAMERA.focal_px,
        baseline_m=0.5,
        huber_px=2.0,
    )
    assert information > 0.0
    assert start + step == pytest.approx(TRUE_READOUT, abs=0.03)


def test_a_frame_that_does_not_turn_says_nothing():
    points, data = _observations(np.random.default_rng(2), np.zeros(3), TRUE_READOUT)
    step, information = readout_evidence(
        np.eye(4),
        points,
        data.xy_norm,
        1.0 / data.depth_m,
        readout_derivative(data, np.eye(3)),
        CAMERA.focal_px,
        baseline_m=0.5,
        huber_px=2.0,
    )
    assert (step, information) == (0.0, 0.0)


def test_pooling_weighs_by_information_and_clips():
    estimator = ReadoutEstimator(initial=0.2)
    assert estimator.readout == 0.2
    estimator.add(0.0, 0.3, information=3.0)
    estimator.add(0.1, 0.5, information=1.0)  # its estimate is 0.6
    assert estimator.readout == pytest.approx((3.0 * 0.3 + 1.0 * 0.6) / 4.0)
    estimator.add(0.0, 0.0, information=0.0)  # no evidence: ignored
    assert estimator.readout == pytest.approx(0.375)
    estimator.add(5.0, 0.0, information=100.0)
    assert estimator.readout == 1.0
