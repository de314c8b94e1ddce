"""Wheel odometry of a skid-steer robot from ``sensor_msgs/JointState`` wheel joints.

Each side's travel over a step is the wheel radius times the mean angle increment of that side's
joints (front and rear averaged); joint positions are preferred, joint velocities (trapezoidal
integration) are used when a message carries no positions. Encoder tick counts become radians
with ``ticks_per_revolution``. The pose in ``odom`` (x forward / y left / z up body, REP-103)
is integrated exactly along the arc of constant curvature of each step (SPEC.md §2): with
``Δs = (Δs_r + Δs_l) / 2`` and ``Δθ = (Δs_r − Δs_l) / b`` (``b`` the effective track, the
wheel separation times ``wheel_separation_multiplier`` as Clearpath's skid-steer controller
does), the chord ``Δs · sin(Δθ/2) / (Δθ/2)`` is travelled at heading ``θ + Δθ/2``; a spin in place
(``Δs = 0``) and a straight line (``Δθ = 0``) are the limits of the same formula.

Covariance: each side's travel gets a variance ``k² |Δs_side|`` (slip grows with distance) and the
heading an extra ``k_turn |Δθ|`` (skidding grows with turning); both are propagated through the
Jacobians of the arc step, so the planar pose covariance grows with distance and turning. The twist
``vx = (v_r + v_l)/2``, ``ωz = (v_r − v_l)/b`` gets the variance of wheel speeds with a relative
and an absolute part. Axes the wheels cannot see (z, roll, pitch; vz, ωx, ωy) get
``unobserved_variance``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from vinenav.errors import InputError
from vinenav.types import Array, JointStateSample, OdometrySample


@dataclass(frozen=True)
class WheelOdometryConfig:
    """Geometry and noise of the wheel odometry (Husky A200 defaults, SI units).

    Attributes:
        wheel_radius_m: wheel radius, m.
        wheel_separation_m: distance between left and right wheel centres, m.
        wheel_separation_multiplier: effective track / separation (skid-steer slip in turns).
        wheel_radius_multiplier: effective radius / radius (tyre compression).
        left_joints, right_joints: joint names per side; their increments are averaged.
        ticks_per_revolution: when set, joint positions/velocities are encoder counts (per s).
        frame_id, child_frame_id: odometry frames.
        distance_noise_m2_per_m: ``k²``, variance of a side's travel per metre travelled, m²/m.
        turn_noise_rad2_per_rad: ``k_turn``, heading variance added per radian turned, rad²/rad.
        speed_noise_fraction: 1-σ wheel-speed error as a fraction of the speed.
        speed_noise_floor_m_s: 1-σ wheel-speed error at standstill (quantisation), m/s.
        lateral_velocity_variance: variance of the (zero) lateral velocity, (m/s)².
        unobserved_variance: variance of the axes wheels do not measure.
        initial_variance: variance of x, y, yaw at the first message.
    """

    wheel_radius_m: float = 0.1651
    wheel_separation_m: float = 0.5708
    wheel_separation_multiplier: float = 1.875
    wheel_radius_multiplier: float = 1.0
    left_joints: tuple[str, ...] = ("front_left_wheel", "rear_left_wheel")
    right_joints: tuple[str, ...] = ("front_right_wheel", "rear_right_wheel")
    ticks_per_revolution: float | None = None
    frame_id: str = "odom"
    child_frame_id: str = "base_link"
    distance_noise_m2_per_m: float = 1e-4
    turn_noise_rad2_per_rad: float = 1e-3
    speed_noise_fraction: float = 0.05
    speed_noise_floor_m_s: float = 0.01
    lateral_velocity_variance: float = 1e-3
    unobserved_variance: float = 1e6
    initial_variance: float = 1e-9

    @property
    def track_m(self) -> float:
        """Effective track ``b``, m."""
        return self.wheel_separation_m * self.wheel_separation_multiplier

    @property
    def effective_radius_m(self) -> float:
        """Effective wheel radius, m."""
        return self.wheel_radius_m * self.wheel_radius_multiplier

    def check(self) -> WheelOdometryConfig:
        """Return ``self`` or raise :class:`InputError` naming the first implausible field."""
        positive = ("wheel_radius_m", "wheel_separation_m", "wheel_separation_multiplier",
                    "wheel_radius_multiplier", "unobserved_variance")  # fmt: skip
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise InputError(f"must be > 0, got {getattr(self, name)}", field=name)
        non_negative = ("distance_noise_m2_per_m", "turn_noise_rad2_per_rad",
                        "speed_noise_fraction", "speed_noise_floor_m_s",
                        "lateral_velocity_variance", "initial_variance")  # fmt: skip
        for name in non_negative:
            if not getattr(self, name) >= 0.0:
                raise InputError(f"must be >= 0, got {getattr(self, name)}", field=name)
        if self.ticks_per_revolution is not None and not self.ticks_per_revolution > 0.0:
            raise InputError("must be > 0", field="ticks_per_revolution")
        if not self.left_joints or not self.right_joints:
            raise InputError("each side needs at least one joint", field="left_joints")
        return self


def _chord_factor(dtheta: float) -> tuple[float, float]:
    """``f = sin(u/2)/(u/2)`` and ``df/du`` for the arc step (series near ``u = 0``)."""
    half = 0.5 * dtheta
    if abs(half) < 1e-4:
        return 1.0 - half * half / 6.0, -dtheta / 12.0
    s, c = math.sin(half), math.cos(half)
    return s / half, (half * c - s) / (2.0 * half * half)


class WheelOdometry:
    """Streaming wheel odometry: feed joint states in time order, get odometry samples.

    Attributes:
        distance_m: path length travelled so far (``Σ |Δs|``), m.
        turned_rad: total absolute heading change so far, rad.
        skipped: messages ignored (stamp not after the previous one, or no finite data).
    """

    def __init__(self, config: WheelOdometryConfig | None = None) -> None:
        self.config = (config or WheelOdometryConfig()).check()
        self._x = self._y = self._theta = 0.0
        self._P = np.eye(3) * self.config.initial_variance
        self._last_stamp: float | None = None
        self._last_angles: tuple[float, float] | None = None
        self._last_rates: tuple[float, float] | None = None
        self._indices: dict[tuple[str, ...], tuple[list[int], list[int]]] = {}
        self.distance_m = 0.0
        self.turned_rad = 0.0
        self.skipped = 0

    def _sides(self, names: tuple[str, ...]) -> tuple[list[int], list[int]]:
        cached = self._indices.get(names)
        if cached is not None:
            return cached
        where = {n: i for i, n in enumerate(names)}
        sides = []
        for field, joints in (("left_joints", self.config.left_joints),
                              ("right_joints", self.config.right_joints)):  # fmt: skip
            found = [where[j] for j in joints if j in where]
            if not found:
                raise InputError(
                    f"none of the joints {list(joints)} is in the message (it has {list(names)})",
                    field=field,
                )
            sides.append(found)
        self._indices[names] = (sides[0], sides[1])
        return sides[0], sides[1]

    def _side_values(
        self, values: Array, sides: tuple[list[int], list[int]]
    ) -> tuple[float, float]:
        scale = 1.0
        if self.config.ticks_per_revolution is not None:
            scale = 2.0 * math.pi / self.config.ticks_per_revolution
        left = float(np.mean(values[sides[0]])) * scale
        right = float(np.mean(values[sides[1]])) * scale
        return left, right

    def update(self, sample: JointStateSample) -> OdometrySample | None:
        """Advance by one joint state; ``None`` if it is skipped (stale stamp, or neither finite
        positions nor velocities for every joint).

        Raises:
            InputError: the message holds none of a side's joints.
        """
        names = tuple(sample.names)
        sides = self._sides(names)
        pos = np.asarray(sample.positions_rad, dtype=np.float64)
        vel = np.asarray(sample.velocities_rad_s, dtype=np.float64)
        has_pos = pos.shape == (len(names),) and bool(np.all(np.isfinite(pos)))
        has_vel = vel.shape == (len(names),) and bool(np.all(np.isfinite(vel)))
        if not (has_pos or has_vel):
            self.skipped += 1  # neither finite positions nor velocities for all joints
            return None
        angles = self._side_values(pos, sides) if has_pos else None
        rates = self._side_values(vel, sides) if has_vel else None
        if self._last_stamp is None:
            self._last_stamp, self._last_angles, self._last_rates = sample.stamp_s, angles, rates
            return self._sample(sample.stamp_s, 0.0, 0.0, 0.0)
        dt = sample.stamp_s - self._last_stamp
        if not dt > 0.0:
            self.skipped += 1
            return None
        r = self.config.effective_radius_m
        if angles is not None and self._last_angles is not None:
            d_left = r * (angles[0] - self._last_angles[0])
            d_right = r * (angles[1] - self._last_angles[1])
        elif rates is not None and self._last_rates is not None:
            d_left = r * 0.5 * (rates[0] + self._last_rates[0]) * dt
            d_right = r * 0.5 * (rates[1] + self._last_rates[1]) * dt
        elif rates is not None:
            d_left, d_right = r * rates[0] * dt, r * rates[1] * dt
        else:
            self.skipped += 1  # positions resumed after velocity-only messages: re-anchor
            self._last_stamp, self._last_angles, self._last_rates = sample.stamp_s, angles, rates
            return None
        self._last_stamp, self._last_angles, self._last_rates = sample.stamp_s, angles, rates
        self._step(d_left, d_right)
        return self._sample(sample.stamp_s, d_left / dt, d_right / dt, dt)

    def _step(self, d_left: float, d_right: float) -> None:
        cfg = self.config
        b = cfg.track_m
        ds = 0.5 * (d_right + d_left)
        dtheta = (d_right - d_left) / b
        f, df = _chord_factor(dtheta)
        phi = self._theta + 0.5 * dtheta
        cphi, sphi = math.cos(phi), math.sin(phi)
        # Jacobians of (x', y', θ') w.r.t. the pose (F_p) and the side travels (F_d = J_u · U).
        F_p = np.array([[1.0, 0.0, -ds * f * sphi], [0.0, 1.0, ds * f * cphi], [0.0, 0.0, 1.0]])
        J_u = np.array(
            [
                [f * cphi, ds * (df * cphi - 0.5 * f * sphi)],
                [f * sphi, ds * (df * sphi + 0.5 * f * cphi)],
                [0.0, 1.0],
            ]
        )  # columns: ∂/∂Δs, ∂/∂Δθ
        U = np.array([[0.5, 0.5], [1.0 / b, -1.0 / b]])  # (Δs, Δθ) from (Δs_r, Δs_l)
        F_d = J_u @ U
        Q_d = np.diag([cfg.distance_noise_m2_per_m * abs(d_right),
                       cfg.distance_noise_m2_per_m * abs(d_left)])  # fmt: skip
        self._P = F_p @ self._P @ F_p.T + F_d @ Q_d @ F_d.T
        self._P[2, 2] += cfg.turn_noise_rad2_per_rad * abs(dtheta)
        self._x += ds * f * cphi
        self._y += ds * f * sphi
        self._theta = math.remainder(self._theta + dtheta, 2.0 * math.pi)
        self.distance_m += abs(ds)
        self.turned_rad += abs(dtheta)

    def _sample(self, stamp_s: float, v_left: float, v_right: float, dt: float) -> OdometrySample:
        cfg = self.config
        big = cfg.unobserved_variance
        pose_cov = np.diag([0.0, 0.0, big, big, big, 0.0])
        pose_cov[np.ix_([0, 1, 5], [0, 1, 5])] = self._P
        var_l = (cfg.speed_noise_fraction * v_left) ** 2 + cfg.speed_noise_floor_m_s**2
        var_r = (cfg.speed_noise_fraction * v_right) ** 2 + cfg.speed_noise_floor_m_s**2
        b = cfg.track_m
        twist_cov = np.diag([(var_r + var_l) / 4.0, cfg.lateral_velocity_variance, big, big, big,
                             (var_r + var_l) / b**2])  # fmt: skip
        twist_cov[0, 5] = twist_cov[5, 0] = (var_r - var_l) / (2.0 * b)
        half = 0.5 * self._theta
        return OdometrySample(
            stamp_s=stamp_s,
            frame_id=cfg.frame_id,
            child_frame_id=cfg.child_frame_id,
            position_xyz=np.array([self._x, self._y, 0.0]),
            quat_xyzw=np.array([0.0, 0.0, math.sin(half), math.cos(half)]),
            pose_cov=pose_cov,
            linear_velocity=np.array([0.5 * (v_right + v_left), 0.0, 0.0]),
            angular_velocity=np.array([0.0, 0.0, (v_right - v_left) / b]),
            twist_cov=twist_cov,
        )


def wheel_odometry_from_joint_states(
    samples: Iterable[JointStateSample], config: WheelOdometryConfig | None = None
) -> list[OdometrySample]:
    """Odometry (``odom`` → ``base_link``) of every usable joint state, in input order.

    The first message defines the origin (pose zero, heading zero, zero twist).
    """
    odometry = WheelOdometry(config)
    out = []
    for sample in samples:
        result = odometry.update(sample)
        if result is not None:
            out.append(result)
    return out
