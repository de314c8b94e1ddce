"""A synthetic Husky drive with known truth: wheel joint states, IMU and GNSS fixes, with noise."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from vinenav.odometry.geodesy import geodetic_from_enu
from vinenav.odometry.wheel import WheelOdometryConfig
from vinenav.types import (
    ImuSample,
    JointStateSample,
    NavSatFixSample,
    OdometrySample,
    StaticTransform,
)

DATUM = (38.0, 23.9, 150.0)  # a vineyard near Spata, Athens
JOINTS = ("front_left_wheel", "front_right_wheel", "rear_left_wheel", "rear_right_wheel")
LEVER_ARM = np.array([-0.2, 0.1, 0.6])  # base_link -> gps_link, m
T0 = 1000.0


@dataclass
class Drive:
    """Truth at 1 kHz and the sensor streams derived from it."""

    stamps_s: np.ndarray
    xy: np.ndarray
    yaw: np.ndarray
    joints: list[JointStateSample]
    imu: list[ImuSample]
    fixes: list[NavSatFixSample]
    transforms: list[StaticTransform]


def speeds(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forward speed (m/s) and yaw rate (rad/s): straight, a half-turn, straight, an S-bend."""
    v = np.full_like(t, 0.8)
    w = np.zeros_like(t)
    w[(t >= 15.0) & (t < 25.0)] = np.pi / 10.0
    w[(t >= 40.0) & (t < 50.0)] = 0.25 * np.sin(
        2.0 * np.pi * (t[(t >= 40.0) & (t < 50.0)] - 40) / 10
    )
    v[t < 1.0] = 0.8 * t[t < 1.0]
    return v, w


def make_drive(
    rng: np.random.Generator,
    duration_s: float = 60.0,
    start_xy: tuple[float, float] = (2.0, 1.0),
    start_yaw: float = 0.3,
    config: WheelOdometryConfig | None = None,
    slip: float = 0.01,
    gnss_sigma_m: float = 0.02,
    imu_yaw_sigma_rad: float = 0.01,
) -> Drive:
    """Integrate the truth exactly, then sample wheels (50 Hz), IMU (100 Hz), GNSS (5 Hz)."""
    cfg = config or WheelOdometryConfig()
    dt = 1e-3
    t = np.arange(0.0, duration_s + dt / 2, dt)
    v, w = speeds(t)
    yaw = start_yaw + np.concatenate(([0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * dt)))
    heading = 0.5 * (yaw[1:] + yaw[:-1])
    steps = (
        np.column_stack((np.cos(heading), np.sin(heading))) * (0.5 * (v[1:] + v[:-1]) * dt)[:, None]
    )
    xy = np.asarray(start_xy) + np.vstack(([0.0, 0.0], np.cumsum(steps, axis=0)))
    b, r = cfg.track_m, cfg.effective_radius_m
    scale = 1.0 + rng.normal(0.0, slip, 4)  # per-wheel effective radius error (slip)
    s_left = np.concatenate(
        ([0.0], np.cumsum(0.5 * ((v - w * b / 2)[1:] + (v - w * b / 2)[:-1]) * dt))
    )
    s_right = np.concatenate(
        ([0.0], np.cumsum(0.5 * ((v + w * b / 2)[1:] + (v + w * b / 2)[:-1]) * dt))
    )
    quantum = 2.0 * np.pi / 4096.0
    joints = []
    for k in range(0, len(t), 20):
        angles = np.array([s_left[k], s_right[k], s_left[k], s_right[k]]) / r * scale
        rates = np.array([v[k] - w[k] * b / 2, v[k] + w[k] * b / 2] * 2) / r * scale
        joints.append(
            JointStateSample(T0 + t[k], JOINTS, np.round(angles / quantum) * quantum, rates)
        )
    imu = []
    for k in range(0, len(t), 10):
        q = Rotation.from_euler("z", yaw[k] + rng.normal(0.0, imu_yaw_sigma_rad)).as_quat()
        gyro = np.array([0.0, 0.0, w[k]]) + rng.normal(0, 0.01, 3)
        accel = np.array([0.0, 0.0, 9.81]) + rng.normal(0, 0.05, 3)
        cov = np.eye(3) * imu_yaw_sigma_rad**2
        imu.append(
            ImuSample(
                T0 + t[k], "imu_link", q, cov, gyro, np.eye(3) * 1e-4, accel, np.eye(3) * 0.01
            )
        )
    fixes = []
    for k in range(0, len(t), 200):
        R = Rotation.from_euler("z", yaw[k])
        antenna = np.array([*xy[k], 0.0]) + R.apply(LEVER_ARM) + rng.normal(0.0, gnss_sigma_m, 3)
        lat, lon, alt = geodetic_from_enu(antenna[0], antenna[1], antenna[2], DATUM)
        cov = np.diag([gnss_sigma_m**2] * 2 + [(2 * gnss_sigma_m) ** 2])
        fixes.append(
            NavSatFixSample(T0 + t[k], "gps_link", float(lat), float(lon), float(alt), 2, cov, 2, 4)
        )
    transforms = [
        StaticTransform("base_link", "gps_link", LEVER_ARM.copy(), np.array([0.0, 0.0, 0.0, 1.0])),
        StaticTransform(
            "base_link", "imu_link", np.array([0.1, 0.0, 0.3]), np.array([0.0, 0.0, 0.0, 1.0])
        ),
    ]
    return Drive(T0 + t, xy, yaw, joints, imu, fixes, transforms)


def truth_at(drive: Drive, stamps_s: np.ndarray) -> np.ndarray:
    """(N, 2) true base_link positions at ``stamps_s`` (linear interpolation of the 1 kHz truth)."""
    return np.column_stack([np.interp(stamps_s, drive.stamps_s, drive.xy[:, i]) for i in range(2)])


def positions(samples: list[OdometrySample]) -> np.ndarray:
    """(N, 3) positions of odometry samples."""
    return np.array([s.position_xyz for s in samples])
