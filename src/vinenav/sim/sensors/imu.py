"""UM6-like IMU: orientation in ENU, angular velocity and specific force (gravity included).

Gyro and accelerometer: ``measured = truth + bias + white``, the white noise of standard deviation
``density * sqrt(rate)`` per sample, the bias starting from a draw of ``*_bias_std`` (or the given
``*_bias``) and walking by ``*_bias_walk * sqrt(dt)`` per sample (units of the densities:
rad/s/√Hz and m/s²/√Hz; of the walks: rad/s/√s and m/s²/√s). The orientation is the true one
rotated by a first-order Gauss–Markov error of the given standard deviations (roll, pitch, yaw;
the UM6's own filter output). Data are expressed in ``imu_link``; the lever arm of the mount adds
its centripetal acceleration.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from vinenav.geometry import quat_from_rpy, quat_products_xyzw, quats_xyzw_from_matrices
from vinenav.recording import FRAMES
from vinenav.sim.scenario import Imu
from vinenav.sim.sensors.mounts import mount_matrix
from vinenav.sim.vehicle import VehicleState
from vinenav.types import ImuSample

Array = NDArray[np.float64]


class ImuModel:
    """Turns true vehicle states, sampled at ``spec.rate_hz``, into :class:`ImuSample`."""

    def __init__(self, spec: Imu, rng: np.random.Generator) -> None:
        self.spec = spec
        self.rng = rng
        T = mount_matrix(spec.mount)
        self.R_base_imu = T[:3, :3]
        self.lever_base = T[:3, 3]
        self.dt = 1.0 / spec.rate_hz
        given_g, given_a = spec.gyro_bias_rad_s, spec.accel_bias_m_s2
        self.gyro_bias = (
            np.array(given_g)
            if given_g is not None
            else rng.normal(0.0, spec.gyro_bias_std_rad_s, 3)
        )
        self.accel_bias = (
            np.array(given_a)
            if given_a is not None
            else rng.normal(0.0, spec.accel_bias_std_m_s2, 3)
        )
        self.orientation_std = np.asarray(spec.orientation_std_rad)
        self.orientation_error = rng.normal(0.0, 1.0, 3) * self.orientation_std
        self.gyro_sigma = spec.gyro_noise_density * math.sqrt(spec.rate_hz)
        self.accel_sigma = spec.accel_noise_density * math.sqrt(spec.rate_hz)
        self.gravity = np.array([0.0, 0.0, spec.gravity_m_s2])

    def sample(self, state: VehicleState) -> ImuSample:
        """One measurement at ``state.stamp_s``."""
        spec, rng, dt = self.spec, self.rng, self.dt
        self.gyro_bias = self.gyro_bias + spec.gyro_bias_walk * math.sqrt(dt) * rng.standard_normal(
            3
        )
        self.accel_bias = self.accel_bias + spec.accel_bias_walk * math.sqrt(
            dt
        ) * rng.standard_normal(3)
        decay = math.exp(-dt / spec.orientation_time_constant_s)
        self.orientation_error = decay * self.orientation_error + math.sqrt(1.0 - decay**2) * (
            self.orientation_std * rng.standard_normal(3)
        )

        R_map_base = state.rotation
        R_map_imu = R_map_base @ self.R_base_imu
        omega_base = state.omega_body
        centripetal = _cross(omega_base, _cross(omega_base, self.lever_base))
        accel_map = state.accel_world + R_map_base @ centripetal
        specific_force = R_map_imu.T @ (accel_map + self.gravity)
        gyro = self.R_base_imu.T @ omega_base

        roll, pitch, yaw = (float(v) for v in self.orientation_error)
        quat = quat_products_xyzw(
            quat_from_rpy(roll, pitch, yaw), quats_xyzw_from_matrices(R_map_imu)[0]
        )
        return ImuSample(
            stamp_s=state.stamp_s,
            frame_id=FRAMES.imu,
            quat_xyzw=quat,
            orientation_cov=np.diag(self.orientation_std**2),
            angular_velocity=gyro + self.gyro_bias + self.gyro_sigma * rng.standard_normal(3),
            angular_velocity_cov=np.eye(3) * self.gyro_sigma**2,
            linear_acceleration=specific_force
            + self.accel_bias
            + self.accel_sigma * rng.standard_normal(3),
            linear_acceleration_cov=np.eye(3) * self.accel_sigma**2,
        )


def _cross(a: Array, b: Array) -> Array:
    """Cross product of two 3-vectors (numpy's is slow for single vectors)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )
