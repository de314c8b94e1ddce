"""Wheel odometry: exact on constant-curvature arcs and spins, covariance growing with motion."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from vinenav.errors import InputError
from vinenav.odometry.config_files import read_wheel_config
from vinenav.odometry.wheel import (
    WheelOdometry,
    WheelOdometryConfig,
    wheel_odometry_from_joint_states,
)
from vinenav.types import JointStateSample

REPO = Path(__file__).resolve().parents[2]
JOINTS = ("front_left_wheel", "front_right_wheel", "rear_left_wheel", "rear_right_wheel")
CFG = WheelOdometryConfig()


def joint_states(v_left, v_right, duration_s=10.0, rate_hz=50.0, use="both", jitter=None):
    """Constant side speeds (m/s) as joint states (rad, rad/s) of all four wheels."""
    r = CFG.effective_radius_m
    n = round(duration_s * rate_hz) + 1
    stamps = np.arange(n) / rate_hz
    if jitter is not None:
        stamps = stamps + jitter.uniform(-0.004, 0.004, n) * (np.arange(n) > 0)
    out = []
    for t in stamps:
        pos = np.array([v_left, v_right, v_left, v_right]) * t / r
        vel = np.array([v_left, v_right, v_left, v_right]) / r
        out.append(
            JointStateSample(
                float(t),
                JOINTS,
                pos if use in ("both", "positions") else np.array([]),
                vel if use in ("both", "velocities") else np.array([]),
            )
        )
    return out


def closed_form_arc(v_left, v_right, t):
    """Pose (x, y, yaw) after ``t`` s of constant side speeds from the origin (SPEC.md §2)."""
    b = CFG.track_m
    omega = (v_right - v_left) / b
    v = 0.5 * (v_right + v_left)
    if omega == 0.0:
        return v * t, 0.0, 0.0
    R = v / omega
    theta = omega * t
    return R * math.sin(theta), R * (1.0 - math.cos(theta)), theta


@pytest.mark.parametrize("use", ["both", "positions", "velocities"])
@pytest.mark.parametrize(
    ("v_left", "v_right"), [(0.5, 0.8), (0.9, 0.1), (0.6, 0.6), (-0.4, -0.7), (0.3, -0.2)]
)
def test_constant_curvature_arc_is_exact(v_left, v_right, use):
    rng = np.random.default_rng(3)
    out = wheel_odometry_from_joint_states(joint_states(v_left, v_right, use=use, jitter=rng))
    for sample in out[:: len(out) // 7]:
        x, y, yaw = closed_form_arc(v_left, v_right, sample.stamp_s)
        got_yaw = 2.0 * math.atan2(sample.quat_xyzw[2], sample.quat_xyzw[3])
        assert sample.position_xyz[0] == pytest.approx(x, abs=1e-9)
        assert sample.position_xyz[1] == pytest.approx(y, abs=1e-9)
        assert math.remainder(got_yaw - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    last = out[-1]
    assert last.linear_velocity[0] == pytest.approx(0.5 * (v_left + v_right), abs=1e-9)
    assert last.angular_velocity[2] == pytest.approx((v_right - v_left) / CFG.track_m, abs=1e-9)


def test_spin_in_place_stays_put_and_turns_by_the_closed_form():
    odometry = WheelOdometry()
    out = [odometry.update(s) for s in joint_states(-0.3, 0.3, duration_s=20.0)]
    omega = 0.6 / CFG.track_m
    positions = np.array([s.position_xyz for s in out])
    assert np.abs(positions).max() < 1e-12
    assert odometry.turned_rad == pytest.approx(omega * 20.0, rel=1e-12)
    assert odometry.distance_m == pytest.approx(0.0, abs=1e-12)
    yaw_var = np.array([s.pose_cov[5, 5] for s in out])
    assert np.all(np.diff(yaw_var) > 0.0)  # turning alone grows the heading variance


def test_pose_covariance_is_monotone_in_distance_and_turning():
    straight = wheel_odometry_from_joint_states(joint_states(0.7, 0.7, duration_s=30.0))
    var_xy = np.array([s.pose_cov[0, 0] + s.pose_cov[1, 1] for s in straight])
    assert np.all(np.diff(var_xy) > 0.0)
    dets = [np.linalg.det(s.pose_cov[np.ix_([0, 1, 5], [0, 1, 5])]) for s in straight[1:]]
    assert np.all(np.diff(dets) > 0.0)
    turning = wheel_odometry_from_joint_states(joint_states(0.55, 0.85, duration_s=30.0))
    # same distance (mean speed 0.7 m/s): turning adds heading and hence cross-track variance
    assert turning[-1].pose_cov[5, 5] > straight[-1].pose_cov[5, 5]
    assert np.trace(turning[-1].pose_cov[:2, :2]) > 0.0
    for s in straight:
        assert np.all(np.linalg.eigvalsh(s.pose_cov) >= 0.0)
        assert np.all(np.linalg.eigvalsh(s.twist_cov) > 0.0)


def test_front_and_rear_are_averaged_and_ticks_are_converted():
    r, b = CFG.effective_radius_m, CFG.track_m
    # the rear left wheel slips: it turns 10 % more than the front left one
    samples = [
        JointStateSample(t, JOINTS, np.array([1.0, 2.0, 1.1, 2.0]) * t, np.array([]))
        for t in (0.0, 1.0)
    ]
    out = wheel_odometry_from_joint_states(samples)
    d_left, d_right = 1.05 * r, 2.0 * r
    assert out[-1].linear_velocity[0] == pytest.approx(0.5 * (d_left + d_right))
    assert out[-1].angular_velocity[2] == pytest.approx((d_right - d_left) / b)
    cpr = 4096.0
    ticks = [JointStateSample(s.stamp_s, JOINTS, s.positions_rad * cpr / (2 * np.pi), np.array([]))
             for s in samples]  # fmt: skip
    tick_out = wheel_odometry_from_joint_states(
        ticks, WheelOdometryConfig(ticks_per_revolution=cpr)
    )
    np.testing.assert_allclose(tick_out[-1].position_xyz, out[-1].position_xyz, atol=1e-12)


def test_stale_stamps_are_skipped_and_missing_joints_are_named():
    odometry = WheelOdometry()
    first, second = joint_states(0.5, 0.5, duration_s=0.02)
    assert odometry.update(first) is not None
    assert odometry.update(first) is None
    assert odometry.skipped == 1
    assert odometry.update(second) is not None
    bad = JointStateSample(1.0, ("left", "right"), np.zeros(2), np.array([]))
    with pytest.raises(InputError, match="left_joints"):
        WheelOdometry().update(bad)
    empty = JointStateSample(1.0, JOINTS, np.array([]), np.array([]))
    nan = JointStateSample(1.5, JOINTS, np.full(4, np.nan), np.array([1.0, 1.0, np.nan, 1.0]))
    assert odometry.update(empty) is None and odometry.update(nan) is None
    assert odometry.skipped == 3


def test_husky_yaml_is_the_default_and_bad_yaml_is_refused(tmp_path):
    assert read_wheel_config(REPO / "configs" / "husky_wheel.yaml") == WheelOdometryConfig()
    ros2 = tmp_path / "ros2.yaml"
    ros2.write_text("wheel:\n  ros__parameters:\n    wheel_separation_multiplier: 1.5\n")
    assert read_wheel_config(ros2).track_m == pytest.approx(1.5 * 0.5708)
    typo = tmp_path / "typo.yaml"
    typo.write_text("wheel_radius: 0.2\nwheel_separation_m: 0.5\n")
    with pytest.raises(InputError, match="wheel_radius"):
        read_wheel_config(typo)
    negative = tmp_path / "neg.yaml"
    negative.write_text("wheel_radius_m: -0.2\n")
    with pytest.raises(InputError, match="wheel_radius_m"):
        read_wheel_config(negative)
