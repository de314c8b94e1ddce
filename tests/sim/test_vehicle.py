"""Kinematic skid-steer: limits, slip, wheel rates, terrain height and tilt."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vinenav.geometry import rotation_from_quat
from vinenav.sim.scenario import Terrain as TerrainSpec
from vinenav.sim.scenario import Vehicle
from vinenav.sim.terrain import make_terrain
from vinenav.sim.vehicle import SkidSteerVehicle, interpolate_state

DT = 0.01
BOUNDS = (-20.0, -20.0, 20.0, 20.0)


def _vehicle(bumps: float = 0.0, soil_slip: float = 0.02, **spec: float) -> SkidSteerVehicle:
    terrain = make_terrain(TerrainSpec(bump_amplitude_m=bumps), BOUNDS, np.random.default_rng(3))
    return SkidSteerVehicle(
        Vehicle(**spec), terrain, (0.0, 0.0, 0.0), soil_slip, np.random.default_rng(4)
    )


def test_straight_drive_slips_by_the_soil_slip():
    veh = _vehicle(slip_noise_std=0.0)
    for _ in range(500):
        state = veh.step(DT, 0.5, 0.0)
    assert state.velocity_body[0] == pytest.approx(0.5 * 0.98, abs=1e-9)
    # the 3 m/s² ramp to 0.5 m/s takes 1/6 s: distance = (5 - 1/12) s · 0.49 m/s
    assert veh.x == pytest.approx(0.49 * (5.0 - 0.5 / 3.0 / 2.0), abs=0.005)
    assert abs(veh.y) < 1e-9
    r = Vehicle().wheel_radius_m
    np.testing.assert_allclose(state.wheel_rates_rad_s, 0.5 / r)
    np.testing.assert_allclose(state.wheel_angles_rad * r, veh.x / 0.98, atol=0.01)


def test_speed_acceleration_and_track_limits():
    veh = _vehicle()
    speeds = [veh.step(DT, 5.0, 0.0).velocity_body[0] for _ in range(100)]
    assert max(speeds) <= 1.0 + 1e-6
    assert np.max(np.diff(speeds)) / DT <= 3.0 + 0.3  # slip noise shakes it a little
    v, w = veh.limit(1.0, 1.0)
    assert abs(v) + abs(w) * 0.5 * 0.5708 * 1.875 == pytest.approx(1.0)
    assert v == pytest.approx(w)  # scaled together


def test_turn_in_place_wheels_and_yaw_rate():
    veh = _vehicle(slip_noise_std=0.0)
    for _ in range(300):
        state = veh.step(DT, 0.0, 1.0)
    half_b = 0.5 * 0.5708 * 1.875
    r = 0.1651
    np.testing.assert_allclose(state.wheel_rates_rad_s, [-half_b / r, half_b / r] * 2)
    # yaw rate loses the soil slip and 0.05 per rad/s of turn rate
    assert state.omega_body[2] == pytest.approx(1.0 * (1.0 - 0.02 - 0.05), rel=1e-6)
    assert math.hypot(veh.x, veh.y) < 1e-9


def test_lateral_skid_in_a_left_turn_points_outwards():
    veh = _vehicle(slip_noise_std=0.0)
    for _ in range(300):
        state = veh.step(DT, 0.5, 0.5)
    assert state.velocity_body[1] == pytest.approx(-0.03 * 0.5 * 0.5, rel=1e-6)


def test_height_and_tilt_follow_the_terrain():
    veh = _vehicle(bumps=0.05, slip_noise_std=0.0)
    errors_z, tilts = [], []
    for k in range(1500):
        state = veh.step(DT, 0.6, 0.2 * math.sin(0.01 * k))
        if k < 100:
            continue
        R = rotation_from_quat(state.quat_xyzw)
        contact = state.position_xyz - 0.14493 * R[:, 2]
        errors_z.append(contact[2] - veh.terrain.height_at(contact[0], contact[1]))
        tilts.append(math.acos(R[2, 2]))
    assert np.max(np.abs(errors_z)) < 0.02
    assert np.max(tilts) > 0.01  # the bumps do tilt the robot
    assert np.max(tilts) < 0.2


def test_interpolated_state_lies_between_steps():
    veh = _vehicle()
    a = veh.step(DT, 0.5, 0.5)
    b = veh.step(DT, 0.5, 0.5)
    mid = interpolate_state(a, b, 0.5 * (a.stamp_s + b.stamp_s))
    np.testing.assert_allclose(mid.position_xyz, 0.5 * (a.position_xyz + b.position_xyz))
    assert interpolate_state(a, b, b.stamp_s) is not b
    np.testing.assert_array_equal(interpolate_state(a, b, b.stamp_s).quat_xyzw, b.quat_xyzw)
