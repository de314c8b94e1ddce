"""Settings of the localizer, in robot_localization's vocabulary (one field per parameter).

These are plain frozen dataclasses; :mod:`vinenav.io.rl_params` reads robot_localization YAML
into its own records and :mod:`vinenav.pipeline.fuse` maps them onto these.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vinenav.fusion.filter import ControlConfig
from vinenav.fusion.model import STATE_SIZE, Array

SENSOR_KINDS = ("odom", "pose", "twist", "imu")


@dataclass(frozen=True)
class SensorConfig:
    """One input of the filter (robot_localization's ``odomN``, ``poseN``, ``twistN``, ``imuN``).

    Attributes:
        name: the parameter prefix, e.g. ``odom0``.
        kind: ``odom`` (nav_msgs/Odometry), ``pose`` (PoseWithCovarianceStamped), ``twist``
            (TwistWithCovarianceStamped) or ``imu`` (sensor_msgs/Imu).
        topic: the topic it is read from.
        config: (15,) which state variables to fuse (``<name>_config``).
        differential: fuse pose data as the velocity between consecutive messages.
        relative: fuse pose data relative to the sensor's first message.
        pose_rejection_threshold, twist_rejection_threshold, acceleration_rejection_threshold:
            Mahalanobis gates in sigmas (``inf``: none). ``poseN``/``twistN`` use their single
            ``_rejection_threshold`` through the matching field.
        remove_gravitational_acceleration: IMU only: subtract gravity from the acceleration.
        covariance_scale: factors on the reported covariance of the pose, twist and acceleration
            measurements (vinenav's ``<name>_covariance_scale``; 1: as reported).
    """

    name: str
    kind: str
    topic: str
    config: tuple[bool, ...] = (False,) * STATE_SIZE
    differential: bool = False
    relative: bool = False
    pose_rejection_threshold: float = math.inf
    twist_rejection_threshold: float = math.inf
    acceleration_rejection_threshold: float = math.inf
    remove_gravitational_acceleration: bool = False
    covariance_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        if self.kind not in SENSOR_KINDS:
            raise ValueError(f"sensor {self.name}: kind must be one of {SENSOR_KINDS}")
        if len(self.config) != STATE_SIZE:
            raise ValueError(f"sensor {self.name}: config must have 15 entries")
        if len(self.covariance_scale) != 3 or not all(s > 0.0 for s in self.covariance_scale):
            raise ValueError(f"sensor {self.name}: covariance_scale must be 3 numbers > 0")


@dataclass(frozen=True)
class LocalizerConfig:
    """The whole filter node (robot_localization's ``ekf_node``/``ukf_node`` parameters).

    Attributes:
        sensors: the inputs.
        filter_type: ``ekf`` or ``ukf`` (with ``alpha``, ``kappa``, ``beta``).
        frequency: output (and integration) rate, Hz.
        sensor_timeout: seconds without measurements after which the state is predicted to the
            current time at each cycle (default ``1 / frequency``).
        two_d_mode: force z, roll, pitch and their rates (and az) to 0 in every measurement.
        predict_to_current_time: predict to the cycle time at every cycle.
        smooth_lagged_data, history_length: keep ``history_length`` seconds of states and
            measurements and, when an older measurement arrives, rewind and replay.
        process_noise_covariance, initial_estimate_covariance: (15, 15) matrices.
        initial_state: (15,) state before the first measurement.
        dynamic_process_noise_covariance: scale ``Q``'s pose block by the squared twist norm.
        control: control-term settings (``use_control``), or ``None``.
        gravitational_acceleration: m/s², removed from IMU accelerations when asked.
        world_frame, base_link_frame, base_link_frame_output, odom_frame, map_frame: frames.
        permit_corrected_publication: publish again a stamp already published after a rewind.
        rl_differential_covariance: compatibility: differential velocity covariance as
            robot_localization computes it, ``(Σ_k + Σ_k-1) · dt``, instead of the default
            ``R_k-1ᵀ (Σ_k + Σ_k-1) R_k-1 / dt²`` (variance of a difference quotient).
        rl_ukf_correction: compatibility: the UKF corrects as robot_localization 2.7.5 does
            (sigma points of the prediction, before ``Q``; ``P -= K Pzz Kᵀ``), see
            :mod:`vinenav.fusion.ukf`.
    """

    sensors: tuple[SensorConfig, ...] = ()
    filter_type: str = "ekf"
    alpha: float = 0.001
    kappa: float = 0.0
    beta: float = 2.0
    frequency: float = 30.0
    sensor_timeout: float | None = None
    two_d_mode: bool = False
    predict_to_current_time: bool = False
    smooth_lagged_data: bool = False
    history_length: float = 0.0
    process_noise_covariance: Array | None = None
    initial_estimate_covariance: Array | None = None
    initial_state: Array | None = None
    dynamic_process_noise_covariance: bool = False
    control: ControlConfig | None = None
    gravitational_acceleration: float = 9.80665
    world_frame: str = "odom"
    base_link_frame: str = "base_link"
    base_link_frame_output: str = ""
    odom_frame: str = "odom"
    map_frame: str = "map"
    permit_corrected_publication: bool = False
    rl_differential_covariance: bool = False
    rl_ukf_correction: bool = False

    def __post_init__(self) -> None:
        if self.filter_type not in ("ekf", "ukf"):
            raise ValueError(f"filter_type must be 'ekf' or 'ukf', got {self.filter_type!r}")
        if not (self.frequency > 0.0 and math.isfinite(self.frequency)):
            raise ValueError(f"frequency must be a positive number of Hz, got {self.frequency}")

    @property
    def timeout_s(self) -> float:
        """The sensor timeout in seconds (``1 / frequency`` unless set)."""
        return 1.0 / self.frequency if self.sensor_timeout is None else self.sensor_timeout

    @property
    def output_child_frame(self) -> str:
        """``child_frame_id`` of the output (``base_link_frame_output`` or ``base_link_frame``)."""
        return self.base_link_frame_output or self.base_link_frame


def diagonal(values: list[float] | tuple[float, ...]) -> Array:
    """A (15, 15) diagonal matrix from 15 values (for presets and tests)."""
    return np.diag(np.asarray(values, dtype=np.float64))
