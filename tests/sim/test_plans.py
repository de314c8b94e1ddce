"""Drive plans and the pure-pursuit follower on the true pose."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vinenav.sim.layout import field_bounds
from vinenav.sim.plans import PathFollower, plan_path
from vinenav.sim.presets import preset
from vinenav.sim.runner import STEP_S
from vinenav.sim.scenario import Scenario
from vinenav.sim.terrain import make_terrain
from vinenav.sim.vehicle import SkidSteerVehicle


def _drive(scenario: Scenario, duration_s: float) -> tuple[np.ndarray, PathFollower]:
    path = plan_path(scenario)
    terrain = make_terrain(
        scenario.vineyard.terrain, field_bounds(scenario.vineyard), np.random.default_rng(0)
    )
    x0, y0 = path.points_xy[0]
    veh = SkidSteerVehicle(scenario.vehicle, terrain, (x0, y0, 0.0), 0.02, np.random.default_rng(1))
    follower = PathFollower(path, scenario.plan, np.random.default_rng(2))
    poses = []
    for _ in range(int(duration_s / STEP_S)):
        v, w = follower.command(veh.x, veh.y, veh.yaw, STEP_S)
        veh.step(STEP_S, v, w)
        poses.append((veh.x, veh.y, veh.yaw, v))
    return np.array(poses), follower


def test_thesis_straight_drives_nine_metres_at_0_4():
    scenario = preset("thesis_straight")
    poses, _ = _drive(scenario, 22.5)
    y_alley = 1.25
    assert np.max(np.abs(poses[:, 1] - y_alley)) < 0.02
    # the body covers the commanded distance less the 2 % soil slip
    commanded_m = float(np.sum(poses[:, 3]) * STEP_S)
    assert poses[-1, 0] - poses[0, 0] == pytest.approx(0.98 * commanded_m, abs=0.02)
    cruise = poses[100:-100, 3]
    assert np.mean(cruise) == pytest.approx(0.4, abs=0.03)
    assert 0.005 < np.std(cruise) < 0.05  # the driver's speed noise


def test_row_uturn_comes_back_in_the_next_alley():
    scenario = preset("row_uturn")
    path = plan_path(scenario)
    poses, follower = _drive(scenario, path.nominal_duration_s() / 0.95)
    assert follower.finished
    x, y, yaw, _ = poses[-1]
    assert y == pytest.approx(1.25 + 2.5, abs=0.05)
    assert abs(abs(yaw) - math.pi) < 0.1
    assert x == pytest.approx(-1.0, abs=0.1)
    # the U-turn loop stays in the headland, inside the field and clear of the rows
    d = np.min(np.linalg.norm(path.points_xy[None, :, :] - poses[::20, None, :2], axis=2), axis=1)
    assert np.max(d) < 0.2
