"""Wheel encoders as ``sensor_msgs/JointState``: quantised joint angles and noisy joint rates.

Angles are floored to whole encoder counts (``2π / counts_per_rev`` radians each); rates are the
true wheel rates plus white noise (the motor controller's estimate). Joint order and names as
the Husky's URDF: front_left, front_right, rear_left, rear_right.
"""

from __future__ import annotations

import math

import numpy as np

from vinenav.sim.scenario import WheelEncoders
from vinenav.sim.vehicle import VehicleState
from vinenav.types import JointStateSample

WHEEL_JOINTS = ("front_left_wheel", "front_right_wheel", "rear_left_wheel", "rear_right_wheel")


class WheelEncoderModel:
    """Turns true wheel angles and rates into :class:`JointStateSample`."""

    def __init__(self, spec: WheelEncoders, rng: np.random.Generator) -> None:
        self.spec = spec
        self.rng = rng
        self.count_rad = 2.0 * math.pi / spec.counts_per_rev

    def sample(self, state: VehicleState) -> JointStateSample:
        """One joint state at ``state.stamp_s`` (radians, rad/s)."""
        counts = np.floor(state.wheel_angles_rad / self.count_rad + 1e-9)
        noise = self.spec.velocity_noise_std_rad_s * self.rng.standard_normal(4)
        return JointStateSample(
            stamp_s=state.stamp_s,
            names=WHEEL_JOINTS,
            positions_rad=counts * self.count_rad,
            velocities_rad_s=state.wheel_rates_rad_s + noise,
        )
