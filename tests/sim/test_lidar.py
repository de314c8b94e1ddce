"""LiDAR: ranges to a known landmark within the stated noise; intensities split at 1500."""

from __future__ import annotations

import numpy as np
import pytest

from vinenav.sim.sensors.lidar import LidarModel
from vinenav.sim.world import MATERIALS

THRESHOLD = 1500.0  # the thesis' intensity gate


def _laser_pose(x: float, y: float, z: float, yaw: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = (x, y, z)
    return T


@pytest.fixture(scope="module")
def lidar(thesis_world):
    spec = thesis_world.scenario.sensors.lidar
    return LidarModel(spec, MATERIALS, thesis_world.world.material_of, np.random.default_rng(7))


def test_range_to_a_landmark_within_the_stated_noise(thesis_world, lidar):
    lm_x, lm_y = thesis_world.layout.landmarks_xy[0]
    radius = thesis_world.layout.landmark_radius_m
    z = thesis_world.terrain.height_at(lm_x - 3.0, lm_y) + 0.45
    T = _laser_pose(lm_x - 3.0, lm_y, z)
    centre_beam = int(np.argmin(np.abs(lidar.angles)))
    ranges = np.array(
        [lidar.scan(thesis_world.world.client, 0.0, T).ranges_m[centre_beam] for _ in range(300)]
    )
    error = ranges - (3.0 - radius)
    # systematic part: one offset per device within ±30 mm; statistical part: σ = 12 mm
    assert abs(np.mean(error) - lidar.systematic_m) < 3 * 0.012 / np.sqrt(300) + 0.002
    assert abs(lidar.systematic_m) <= 0.030
    assert np.std(error) == pytest.approx(0.012, rel=0.15)
    assert np.max(np.abs(error)) < 0.030 + 4.5 * 0.012


def test_reflective_tape_alone_returns_above_1500(thesis_world, lidar):
    layout, terrain = thesis_world.layout, thesis_world.terrain
    centres = layout.landmarks_xy
    n_tape = n_other = 0
    for x in np.arange(2.0, 20.0, 1.5):
        for yaw in (0.0, 0.7, -0.7, np.pi):
            y = 1.25
            T = _laser_pose(x, y, terrain.height_at(x, y) + 0.45, yaw)
            scan = lidar.scan(thesis_world.world.client, 0.0, T)
            ok = np.isfinite(scan.ranges_m)
            dirs = lidar.directions_laser @ T[:3, :3].T
            points = T[:2, 3] + scan.ranges_m[ok, None] * dirs[ok, :2]
            d = np.min(np.linalg.norm(points[:, None, :] - centres[None], axis=2), axis=1)
            on_tape = d < layout.landmark_radius_m + 0.08
            far = d > layout.landmark_radius_m + 0.2
            assert np.all(scan.intensities[ok][on_tape] > THRESHOLD)
            assert np.all(scan.intensities[ok][far] < THRESHOLD)
            assert np.all(scan.intensities[~ok] == 0.0)
            n_tape += int(on_tape.sum())
            n_other += int(far.sum())
    assert n_tape > 50 and n_other > 3000


def test_scan_geometry_matches_the_lms111(lidar):
    assert lidar.beam_count == 541
    assert lidar.angles[0] == pytest.approx(-0.75 * np.pi)
    assert lidar.angles[-1] == pytest.approx(0.75 * np.pi)


def test_untextured_world_casts_the_same_rays(thesis_world):
    from vinenav.sim.scene import build_scene

    bare = build_scene(thesis_world.scenario, textured=False)
    try:
        spec = thesis_world.scenario.sensors.lidar
        T = _laser_pose(4.0, 1.25, thesis_world.terrain.height_at(4.0, 1.25) + 0.45, 0.3)
        scans = []
        for scene_world in (thesis_world.world, bare.world):
            model = LidarModel(spec, MATERIALS, scene_world.material_of, np.random.default_rng(2))
            scans.append(model.scan(scene_world.client, 0.0, T))
        np.testing.assert_array_equal(scans[0].ranges_m, scans[1].ranges_m)
        np.testing.assert_array_equal(scans[0].intensities, scans[1].intensities)
    finally:
        bare.world.close()
