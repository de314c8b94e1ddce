"""The parameters of one robot_localization filter node (``ekf_node``/``ukf_node``), one model.

:func:`vinenav.io.rl_params.read_rl_params` reads a user's YAML into a :class:`FilterParams`;
:class:`vinenav.fusion.localizer.Localizer` and :class:`vinenav.stream.core.StreamCore` run
it as it is. One field per parameter, named as robot_localization names it, with
robot_localization 2.7.5's defaults; those defaults live here and nowhere else (the reader takes
the default of every key the YAML leaves out from these dataclasses).

Frozen dataclasses rather than pydantic models: the YAML reader has its own typed access whose
errors name the file and key (and accept ROS's string numbers), the filter reads these fields in
its per-message path (plain attribute access on tuples), and matrices are numpy arrays.
Validation raises :class:`~vinenav.errors.InputError` naming the parameter in ``field``; the
reader adds the file.

The state the ``<sensor>_config`` vectors and the matrices index is robot_localization's 15-state
vector (:data:`STATE_NAMES`; see :mod:`vinenav.fusion.model` for units and frames).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from vinenav.errors import InputError

Array = NDArray[np.float64]

STATE_SIZE = 15
STATE_NAMES: tuple[str, ...] = (
    "x", "y", "z", "roll", "pitch", "yaw",
    "vx", "vy", "vz", "vroll", "vpitch", "vyaw",
    "ax", "ay", "az",
)  # fmt: skip
"""robot_localization's state order (the entries of ``_config`` vectors and matrices)."""
SENSOR_KINDS = ("odom", "pose", "twist", "imu")
"""``odom`` (nav_msgs/Odometry), ``pose`` (PoseWithCovarianceStamped), ``twist``
(TwistWithCovarianceStamped), ``imu`` (sensor_msgs/Imu)."""
FILTER_TYPES = ("ekf", "ukf")
DEFAULT_PROCESS_NOISE_DIAGONAL: tuple[float, ...] = (
    0.05, 0.05, 0.06, 0.03, 0.03, 0.06, 0.025, 0.025, 0.04, 0.01, 0.01, 0.02, 0.01, 0.01, 0.015,
)  # fmt: skip
"""robot_localization's default ``process_noise_covariance`` (its diagonal, per second, in the
squared units of :data:`STATE_NAMES`)."""
DEFAULT_INITIAL_VARIANCE = 1e-9
"""robot_localization's default ``initial_estimate_covariance``: this variance on the diagonal."""
_ACCELERATIONS = slice(12, 15)
_SIX = ("acceleration_limits", "acceleration_gains", "deceleration_limits", "deceleration_gains")


@dataclass(frozen=True)
class ControlConfig:
    """robot_localization's control term: commanded body velocities become accelerations.

    Attributes:
        update_mask: (6,) which of vx vy vz vroll vpitch vyaw the command drives.
        timeout_s: a command older than this (s) counts as zero.
        acceleration_limits, acceleration_gains, deceleration_limits, deceleration_gains: (6,)
            per-variable limits (m/s², rad/s²) and gains (1/s).
    """

    update_mask: tuple[bool, ...] = (False,) * 6
    timeout_s: float = 0.0
    acceleration_limits: tuple[float, ...] = (1.0,) * 6
    acceleration_gains: tuple[float, ...] = (1.0,) * 6
    deceleration_limits: tuple[float, ...] = (1.0,) * 6
    deceleration_gains: tuple[float, ...] = (1.0,) * 6


@dataclass(frozen=True)
class SensorParams:
    """One input of the filter: robot_localization's ``odomN``, ``poseN``, ``twistN``, ``imuN``.

    Attributes:
        name: the parameter prefix, e.g. ``odom0``.
        kind: the message type (:data:`SENSOR_KINDS`).
        topic: the topic it is read from.
        config: (15,) which state variables to fuse (``<name>_config``, :data:`STATE_NAMES`).
        differential: fuse pose data as the velocity between consecutive messages.
        relative: fuse pose data relative to the sensor's first message.
        pose_rejection_threshold, twist_rejection_threshold, acceleration_rejection_threshold:
            Mahalanobis gates in sigmas (``inf``: none). ``poseN``/``twistN`` give their single
            ``_rejection_threshold`` through the matching field.
        remove_gravitational_acceleration: IMU only: subtract gravity from the acceleration.
        covariance_scale: factors on the reported covariance of the pose, twist and acceleration
            measurements (vinenav's ``<name>_covariance_scale``; 1: as reported).

    Raises:
        InputError: an unknown kind (field ``name``), a config of another size, or scales that
            are not three numbers > 0 (field ``<name>_config``, ``<name>_covariance_scale``).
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
            raise InputError(
                f"kind must be one of {', '.join(SENSOR_KINDS)}, got {self.kind!r}", field=self.name
            )
        if len(self.config) != STATE_SIZE:
            raise InputError(
                f"expected {STATE_SIZE} booleans, got {len(self.config)}",
                field=f"{self.name}_config",
            )
        scale = self.covariance_scale
        if len(scale) != 3 or not all(s > 0.0 for s in scale):
            raise InputError(
                f"scales must be 3 numbers > 0, got {list(scale)}",
                field=f"{self.name}_covariance_scale",
            )


@dataclass(frozen=True, eq=False)
class FilterParams:
    """The whole filter node: robot_localization's ``ekf_node``/``ukf_node`` parameters.

    Attributes:
        sensors: the inputs.
        filter_type: ``ekf`` or ``ukf`` (with ``alpha``, ``kappa``, ``beta``).
        frequency: output (and integration) rate, Hz.
        sensor_timeout: seconds without measurements after which the state is predicted to the
            current time at each cycle (``None``: ``1 / frequency``, see :attr:`timeout_s`).
        disabled_at_startup: a live node (``vinenav node``) publishes nothing until its
            ``enable`` service is called (the measurements received before are fused); the
            offline tools, which have no services, ignore it.
        two_d_mode: force z, roll, pitch and their rates (and az) to 0 in every measurement.
        smooth_lagged_data, history_length: keep ``history_length`` seconds of states and
            measurements and, when an older measurement arrives, rewind and replay.
        predict_to_current_time: predict to the cycle time at every cycle.
        permit_corrected_publication: publish again a stamp already published after a rewind.
        publish_tf: broadcast the world → base_link (or map → odom) transform.
        dynamic_process_noise_covariance: scale ``Q``'s pose block by the squared twist norm.
        process_noise_covariance: (15, 15) ``Q`` per second (``None``:
            :data:`DEFAULT_PROCESS_NOISE_DIAGONAL`).
        initial_estimate_covariance: (15, 15) ``P`` before the first measurement (``None``:
            :data:`DEFAULT_INITIAL_VARIANCE` on the diagonal).
        initial_state: (15,) ``x`` before the first measurement (``None``: zeros).
        use_control, control_config, control_timeout: the control term (``control_config``:
            (6,) the commanded vx vy vz vroll vpitch vyaw used; ``control_timeout`` s, ``None``:
            :attr:`timeout_s`); see :attr:`control`.
        acceleration_limits, acceleration_gains, deceleration_limits, deceleration_gains: (6,)
            the control term's limits (m/s², rad/s²) and gains (1/s).
        gravitational_acceleration: m/s², removed from IMU accelerations when asked.
        alpha, kappa, beta: the UKF's unscented transform parameters.
        map_frame, odom_frame, base_link_frame, base_link_frame_output, world_frame: frames
            (``base_link_frame_output`` empty: ``base_link_frame``).
        rl_differential_covariance: vinenav compatibility option (not a YAML key): differential
            velocity covariance as robot_localization computes it, ``(Σ_k + Σ_k-1) · dt``,
            instead of the default ``R_k-1ᵀ (Σ_k + Σ_k-1) R_k-1 / dt²`` (variance of a
            difference quotient).
        rl_ukf_correction: vinenav compatibility option (not a YAML key): the UKF corrects as
            robot_localization 2.7.5 does (see :mod:`vinenav.fusion.ukf`).
        publish_on_measurement: vinenav extension key (robot_localization has no such mode):
            run a cycle at each message's arrival and publish its state at once, instead of
            waiting for the next ``frequency`` cycle (see :mod:`vinenav.fusion.localizer`).
        node: the node name in the YAML the parameters were read from (``""``: ROS 1 flat
            parameters, or built in code).
        warnings: unknown keys and settings robot_localization would also have warned about.

    Raises:
        InputError: a filter type other than ``ekf``/``ukf``, a frequency that is not a positive
            number, or a control vector not of 6 values (named in ``field``).
    """

    sensors: tuple[SensorParams, ...] = ()
    filter_type: str = "ekf"
    frequency: float = 30.0
    sensor_timeout: float | None = None
    disabled_at_startup: bool = False
    two_d_mode: bool = False
    smooth_lagged_data: bool = False
    history_length: float = 0.0
    predict_to_current_time: bool = False
    permit_corrected_publication: bool = False
    publish_tf: bool = True
    dynamic_process_noise_covariance: bool = False
    process_noise_covariance: Array | None = None
    initial_estimate_covariance: Array | None = None
    initial_state: Array | None = None
    use_control: bool = False
    control_config: tuple[bool, ...] = (False,) * 6
    control_timeout: float | None = None
    acceleration_limits: tuple[float, ...] = (1.0,) * 6
    acceleration_gains: tuple[float, ...] = (1.0,) * 6
    deceleration_limits: tuple[float, ...] = (1.0,) * 6
    deceleration_gains: tuple[float, ...] = (1.0,) * 6
    gravitational_acceleration: float = 9.80665
    alpha: float = 0.001
    kappa: float = 0.0
    beta: float = 2.0
    map_frame: str = "map"
    odom_frame: str = "odom"
    base_link_frame: str = "base_link"
    base_link_frame_output: str = ""
    world_frame: str = "odom"
    rl_differential_covariance: bool = False
    rl_ukf_correction: bool = False
    publish_on_measurement: bool = False
    node: str = ""
    warnings: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        if self.filter_type not in FILTER_TYPES:
            raise InputError(
                f"expected 'ekf' or 'ukf', got {self.filter_type!r}", field="filter_type"
            )
        if not (self.frequency > 0.0 and math.isfinite(self.frequency)):
            raise InputError(
                f"must be a positive number of Hz, got {self.frequency}", field="frequency"
            )
        for key in ("control_config", *_SIX):
            if len(getattr(self, key)) != 6:
                raise InputError(f"expected 6 values, got {len(getattr(self, key))}", field=key)

    @property
    def timeout_s(self) -> float:
        """The sensor timeout in seconds (``1 / frequency`` unless set)."""
        return 1.0 / self.frequency if self.sensor_timeout is None else self.sensor_timeout

    @property
    def output_child_frame(self) -> str:
        """``child_frame_id`` of the output (``base_link_frame_output`` or ``base_link_frame``)."""
        return self.base_link_frame_output or self.base_link_frame

    @property
    def control(self) -> ControlConfig | None:
        """The control term the filter runs (``None`` without ``use_control``).

        Its mask is ``control_config`` except that an IMU measuring a linear acceleration
        (``imuN_config`` entries ax, ay, az) disables the control of that axis (vx, vy, vz), as
        robot_localization does; its timeout is ``control_timeout`` or :attr:`timeout_s`.
        """
        if not self.use_control:
            return None
        mask = list(self.control_config)
        for sensor in self.sensors:
            if sensor.kind == "imu":
                for axis, measured in enumerate(sensor.config[_ACCELERATIONS]):
                    if measured:
                        mask[axis] = False
        timeout = self.timeout_s if self.control_timeout is None else self.control_timeout
        return ControlConfig(
            tuple(mask),
            timeout,
            self.acceleration_limits,
            self.acceleration_gains,
            self.deceleration_limits,
            self.deceleration_gains,
        )
