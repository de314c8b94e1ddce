"""Husky A200 moved by a kinematic skid-steer model, with slip and the terrain's height and tilt.

Commands are body speeds ``(v, ω)``; they are limited (speed, acceleration, turn rate) and turned
into left/right track speeds over the effective track ``track_m * track_multiplier`` (Clearpath's
``wheel_separation_multiplier``): ``v_l = v - ω B/2``, ``v_r = v + ω B/2``; the wheels turn at
``v_side / wheel_radius``. The body then moves slower than its wheels (longitudinal slip growing
with soil slip and turn rate, plus noise) and skids sideways in turns (lateral slip). Height, roll
and pitch follow a plane fitted to the ground under the four wheels through a first-order
suspension lag. Frames: world ``map`` (ENU), body ``base_link`` (x forward, y left, z up).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.geometry import (
    quat_conjugate,
    quat_from_rotvec,
    quat_from_rpy,
    quat_products_xyzw,
    rotation_from_quat,
    rotvec_from_quat,
)
from vinenav.sim.scenario import Vehicle as VehicleSpec
from vinenav.sim.terrain import Terrain

Array = NDArray[np.float64]
SUSPENSION_TIME_CONSTANT_S = 0.05
SLIP_TIME_CONSTANT_S = 0.5
STAMP_TOLERANCE_S = 1e-9
WHEEL_SIDES = np.array([1, -1, 1, -1])  # front_left, front_right, rear_left, rear_right


@dataclass(frozen=True, eq=False)
class VehicleState:
    """The true state of ``base_link`` at ``stamp_s``.

    Attributes:
        stamp_s: time, seconds.
        position_xyz: origin of base_link in map, metres.
        quat_xyzw: orientation of base_link in map.
        velocity_world: velocity of the origin in map, m/s.
        accel_world: acceleration of the origin in map, m/s² (gravity not included).
        omega_body: angular velocity in base_link, rad/s.
        wheel_angles_rad: (4,) front_left, front_right, rear_left, rear_right joint angles.
        wheel_rates_rad_s: (4,) the same joints' rates.
    """

    stamp_s: float
    position_xyz: Array
    quat_xyzw: Array
    velocity_world: Array
    accel_world: Array
    omega_body: Array
    wheel_angles_rad: Array
    wheel_rates_rad_s: Array

    @property
    def rotation(self) -> Array:
        """(3, 3) rotation ``R_map_base``."""
        return rotation_from_quat(self.quat_xyzw)

    @property
    def velocity_body(self) -> Array:
        """Velocity of the origin expressed in base_link, m/s."""
        return np.asarray(self.rotation.T @ self.velocity_world)


def interpolate_state(a: VehicleState, b: VehicleState, stamp_s: float) -> VehicleState:
    """The state at ``stamp_s`` between ``a`` and ``b`` (linear, rotations by geodesic)."""
    if abs(stamp_s - b.stamp_s) < STAMP_TOLERANCE_S:
        return dataclasses.replace(b, stamp_s=stamp_s)
    span = b.stamp_s - a.stamp_s
    s = 0.0 if span <= 0.0 else min(max((stamp_s - a.stamp_s) / span, 0.0), 1.0)
    delta = rotvec_from_quat(quat_products_xyzw(quat_conjugate(a.quat_xyzw), b.quat_xyzw))
    quat = quat_products_xyzw(a.quat_xyzw, quat_from_rotvec(s * delta))

    def lerp(u: Array, v: Array) -> Array:
        return np.asarray(u + s * (v - u))

    return VehicleState(
        stamp_s,
        lerp(a.position_xyz, b.position_xyz),
        quat,
        lerp(a.velocity_world, b.velocity_world),
        lerp(a.accel_world, b.accel_world),
        lerp(a.omega_body, b.omega_body),
        lerp(a.wheel_angles_rad, b.wheel_angles_rad),
        lerp(a.wheel_rates_rad_s, b.wheel_rates_rad_s),
    )


class SkidSteerVehicle:
    """Integrates the Husky's motion in fixed steps; :attr:`state` is the latest true state."""

    def __init__(
        self,
        spec: VehicleSpec,
        terrain: Terrain,
        start_xy_yaw: tuple[float, float, float],
        soil_slip: float,
        rng: np.random.Generator,
    ) -> None:
        self.spec = spec
        self.terrain = terrain
        self.soil_slip = soil_slip
        self.rng = rng
        self.track_eff_m = spec.track_m * spec.track_multiplier
        self.x, self.y, self.yaw = start_xy_yaw
        self.v_wheels = 0.0
        self.w_wheels = 0.0
        self.slip_noise = 0.0
        self.wheel_angles = np.zeros(4)
        self.z, self.roll, self.pitch = self._ground_plane()
        position = np.array([self.x, self.y, self.z])
        self.state = VehicleState(
            0.0, position, self._quat(), np.zeros(3), np.zeros(3), np.zeros(3),
            np.zeros(4), np.zeros(4),
        )  # fmt: skip

    def _ground_plane(self) -> tuple[float, float, float]:
        """(z of base_link, roll, pitch) from the ground under the four wheels."""
        half_l, half_w = 0.5 * self.spec.wheelbase_m, 0.5 * self.spec.track_m
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        h = [
            self.terrain.height_at(self.x + c * dx - s * dy, self.y + s * dx + c * dy)
            for dx, dy in (
                (half_l, half_w),
                (half_l, -half_w),
                (-half_l, half_w),
                (-half_l, -half_w),
            )
        ]
        slope_x = (h[0] + h[1] - h[2] - h[3]) / (4.0 * half_l)
        slope_y = (h[0] + h[2] - h[1] - h[3]) / (4.0 * half_w)
        pitch = -math.atan(slope_x)
        roll = math.atan(slope_y * math.cos(pitch))
        z = 0.25 * sum(h) + self.spec.base_height_m / (math.cos(roll) * math.cos(pitch))
        return z, roll, pitch

    def _quat(self) -> Array:
        return quat_from_rpy(self.roll, self.pitch, self.yaw)

    def limit(self, v_cmd: float, w_cmd: float) -> tuple[float, float]:
        """Clip a body-speed command to the speed and turn-rate limits and to what each track can
        do (``|v| + |ω| B/2 <= max_speed``)."""
        spec = self.spec
        v = min(max(v_cmd, -spec.max_speed_m_s), spec.max_speed_m_s)
        w = min(max(w_cmd, -spec.max_yaw_rate_rad_s), spec.max_yaw_rate_rad_s)
        demand = abs(v) + abs(w) * 0.5 * self.track_eff_m
        if demand > spec.max_speed_m_s:
            scale = spec.max_speed_m_s / demand
            v, w = v * scale, w * scale
        return v, w

    def step(self, dt: float, v_cmd: float, w_cmd: float) -> VehicleState:
        """Advance by ``dt`` seconds under the command ``(v_cmd m/s, w_cmd rad/s)``."""
        spec = self.spec
        v_target, w_target = self.limit(v_cmd, w_cmd)
        dv = spec.max_accel_m_s2 * dt
        dw = spec.max_yaw_accel_rad_s2 * dt
        self.v_wheels += min(max(v_target - self.v_wheels, -dv), dv)
        self.w_wheels += min(max(w_target - self.w_wheels, -dw), dw)

        decay = math.exp(-dt / SLIP_TIME_CONSTANT_S)
        kick = spec.slip_noise_std * math.sqrt(1.0 - decay * decay)
        self.slip_noise = decay * self.slip_noise + kick * float(self.rng.standard_normal())
        slip = self.soil_slip + spec.slip_per_yaw_rate * abs(self.w_wheels) + self.slip_noise
        slip = min(max(slip, 0.0), 0.9)
        v_body = self.v_wheels * (1.0 - slip)
        w_body = self.w_wheels * (1.0 - slip)
        vy_body = -spec.lateral_slip_gain * self.v_wheels * self.w_wheels

        yaw_mid = self.yaw + 0.5 * w_body * dt
        c, s = math.cos(yaw_mid), math.sin(yaw_mid)
        self.x += (c * v_body - s * vy_body) * dt
        self.y += (s * v_body + c * vy_body) * dt
        self.yaw = math.atan2(math.sin(self.yaw + w_body * dt), math.cos(self.yaw + w_body * dt))

        z_t, roll_t, pitch_t = self._ground_plane()
        alpha = 1.0 - math.exp(-dt / SUSPENSION_TIME_CONSTANT_S)
        self.z += alpha * (z_t - self.z)
        self.roll += alpha * (roll_t - self.roll)
        self.pitch += alpha * (pitch_t - self.pitch)

        half_b = 0.5 * self.track_eff_m
        side_speed = np.where(WHEEL_SIDES > 0, self.v_wheels - self.w_wheels * half_b,
                              self.v_wheels + self.w_wheels * half_b)  # fmt: skip
        rates = side_speed / spec.wheel_radius_m
        self.wheel_angles = self.wheel_angles + rates * dt

        prev = self.state
        position = np.array([self.x, self.y, self.z])
        quat = self._quat()
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        vz = (position[2] - prev.position_xyz[2]) / dt
        velocity = np.array([c * v_body - s * vy_body, s * v_body + c * vy_body, vz])
        accel = (velocity - prev.velocity_world) / dt if prev.stamp_s > 0.0 else np.zeros(3)
        rel = quat_products_xyzw(quat_conjugate(prev.quat_xyzw), quat)
        omega = rotvec_from_quat(rel) / dt
        self.state = VehicleState(
            prev.stamp_s + dt, position, quat, velocity, accel, omega,
            self.wheel_angles.copy(), rates,
        )  # fmt: skip
        return self.state
