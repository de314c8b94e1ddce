"""RGB-D camera: projection matches the intrinsics, depth noise grows with z², textured frames."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vinenav.sim.scenario import Camera
from vinenav.sim.sensors import mounts
from vinenav.sim.sensors.camera import CameraModel
from vinenav.sim.vehicle import SkidSteerVehicle


def test_depth_noise_grows_with_z_squared():
    spec = Camera()
    cam = CameraModel(spec, np.random.default_rng(0))
    for z in (0.5, 1.0, 2.0, 4.0, 8.0):
        mm = cam.measure_depth(np.full((200, 500), z))
        measured = mm[mm > 0].astype(np.float64) / 1000.0  # at 8 m, 0.1 % fall beyond 10 m
        sigma = spec.depth_noise_per_m2 * z**2
        assert np.mean(measured) == pytest.approx(z, abs=4 * sigma / np.sqrt(mm.size) + 5e-4)
        assert np.std(measured) == pytest.approx(np.hypot(sigma, 0.001 / np.sqrt(12)), rel=0.03)
    # D435: < 2 % at 2 m
    assert spec.depth_noise_per_m2 * 2.0**2 / 2.0 <= 0.02
    out = cam.measure_depth(np.array([[0.1, 0.27, 12.0, np.inf]]))
    np.testing.assert_array_equal(out, 0)


def test_intrinsics_and_info():
    cam = CameraModel(Camera(), np.random.default_rng(0))
    info = cam.info(1.5)
    assert (info.width, info.height) == (640, 480)
    assert info.K[0, 0] == info.K[1, 1] == 615.0
    assert (info.K[0, 2], info.K[1, 2]) == (319.5, 239.5)
    assert info.frame_id == "camera_color_optical_frame"
    wide = CameraModel(Camera(width=848, height=480, rate_hz=30), np.random.default_rng(0))
    assert wide.K[0, 2] == 423.5


@pytest.fixture(scope="module")
def frame(thesis_world):
    scenario = thesis_world.scenario
    vehicle = SkidSteerVehicle(
        scenario.vehicle, thesis_world.terrain, (3.0, 1.25, 0.0), 0.02, np.random.default_rng(0)
    )
    cam = CameraModel(scenario.sensors.camera, np.random.default_rng(1))
    T = mounts.base_matrix(vehicle.state) @ mounts.optical_matrix(scenario.sensors.camera.mount)
    rgb, z = cam.render(thesis_world.world.client, T)
    return cam, T, rgb, z


def test_landmarks_appear_where_the_intrinsics_put_them(thesis_world, frame):
    cam, T, rgb, z = frame
    terrain = thesis_world.terrain
    for lm_x, lm_y in thesis_world.layout.landmarks_xy:
        # the landmark's surface point facing the camera, half a metre above the ground
        p = np.array([lm_x - 0.05, lm_y, terrain.height_at(lm_x, lm_y) + 0.5, 1.0])
        pc = np.linalg.inv(T) @ p
        u = cam.K[0, 0] * pc[0] / pc[2] + cam.K[0, 2]
        v = cam.K[1, 1] * pc[1] / pc[2] + cam.K[1, 2]
        iu, iv = round(u), round(v)
        assert 0 <= iu < 640 and 0 <= iv < 480
        assert z[iv, iu] == pytest.approx(pc[2], abs=0.01 + 0.01 * pc[2])
        r, g, b = (int(c) for c in rgb[iv, iu])
        assert r > 100 and abs(g - b) < 40  # white or red tape, not soil or leaves


def test_frames_between_rows_carry_500_gftt_corners(frame):
    _, _, rgb, z = frame
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    corners = cv2.goodFeaturesToTrack(gray, maxCorners=5000, qualityLevel=0.01, minDistance=7)
    assert corners is not None and len(corners) >= 500
    valid = np.isfinite(z) & (z > 0.28) & (z < 10.0)
    assert valid.mean() > 0.5  # most of the frame has depth
