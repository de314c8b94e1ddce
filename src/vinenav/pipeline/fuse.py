"""``vinenav fuse``: run a robot_localization-configured filter over recorded bags.

Reads the parameter YAML (:mod:`vinenav.io.rl_params`), the sensor topics and ``/tf_static`` of
the bags (:mod:`vinenav.io.rosbag.read`), feeds the messages in record order to the
:class:`~vinenav.stream.core.StreamCore` (the core the live ``vinenav node`` runs), and writes
the published states as a TUM trajectory and/or ``/odometry/filtered`` (``nav_msgs/Odometry``
with covariances) in a rosbag2 MCAP directory.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vinenav import interrupts
from vinenav.errors import InputError
from vinenav.fusion.config import LocalizerConfig, SensorConfig
from vinenav.fusion.filter import ControlConfig
from vinenav.fusion.model import quat_from_rpy
from vinenav.io.rl_params import RlParams, read_rl_params
from vinenav.io.rosbag.read import bag_time_range, read_sensor_messages, read_static_transforms
from vinenav.io.rosbag.write import BagWriter
from vinenav.io.trajectories import write_tum
from vinenav.output_files import Output, bag_kind, check_outputs
from vinenav.stream.core import CoreOutput, StreamCore
from vinenav.types import OdometrySample, StaticTransform, Trajectory

FILTERED_TOPIC = "/odometry/filtered"
"""Topic of the filtered odometry in the output bag (robot_localization's name)."""


@dataclass(frozen=True)
class FuseRequest:
    """What to fuse and where to write it.

    Attributes:
        bag_paths: ROS 1 or ROS 2 bags, read together in record order.
        params_path: robot_localization parameter YAML; ``node`` picks the node in it.
        tum_path: write the filtered poses as TUM here.
        out_bag: write ``/odometry/filtered`` to this new rosbag2 (MCAP) directory.
        static_transforms: ``T_parent_child`` given by the user (they win over ``/tf_static``).
        rl_differential_covariance: robot_localization's differential covariance (× dt).
        rl_ukf_correction: robot_localization's UKF correction (see :mod:`vinenav.fusion.ukf`).
        strict: unknown keys in the parameter YAML are errors instead of warnings.
        overwrite: replace existing outputs (see :mod:`vinenav.output_files`).
    """

    bag_paths: Sequence[Path]
    params_path: Path
    node: str | None = None
    tum_path: Path | None = None
    out_bag: Path | None = None
    static_transforms: Sequence[StaticTransform] = ()
    rl_differential_covariance: bool = False
    rl_ukf_correction: bool = False
    strict: bool = False
    overwrite: bool = False

    def outputs(self) -> list[Output]:
        """The files this request writes."""
        return [
            Output("--tum", self.tum_path),
            Output("--out-bag", self.out_bag, kind=bag_kind("fuse")),
        ]


@dataclass(frozen=True)
class FuseOutcome:
    """Counts per sensor, how many states were published, the final one and warnings."""

    node: str
    filter_type: str
    counts: dict[str, dict[str, int]]
    outputs: int
    final_stamp_s: float | None
    final_position: tuple[float, float, float] | None
    warnings: list[str] = field(default_factory=list)
    tum_path: Path | None = None
    innovations: dict[str, dict[str, float]] = field(default_factory=dict)
    out_bag: Path | None = None
    interrupted: bool = False


def localizer_config_from_params(
    params: RlParams, rl_differential_covariance: bool = False, rl_ukf_correction: bool = False
) -> LocalizerConfig:
    """The :class:`LocalizerConfig` of robot_localization parameters read from YAML."""
    sensors = tuple(
        SensorConfig(
            name=s.name,
            kind=s.kind,
            topic=s.topic,
            config=s.config,
            differential=s.differential,
            relative=s.relative,
            pose_rejection_threshold=s.pose_rejection_threshold,
            twist_rejection_threshold=s.twist_rejection_threshold,
            acceleration_rejection_threshold=s.acceleration_rejection_threshold,
            remove_gravitational_acceleration=s.remove_gravitational_acceleration,
            covariance_scale=s.covariance_scale,
        )
        for s in params.sensors
    )
    control = None
    if params.use_control:
        timeout = params.control_timeout
        if timeout is None:
            timeout = (
                params.sensor_timeout
                if params.sensor_timeout is not None
                else 1.0 / params.frequency
            )
        # An IMU measuring a linear acceleration disables the control of that axis.
        mask = list(params.control_config)
        for s in params.sensors:
            if s.kind == "imu":
                for axis in range(3):
                    if s.config[12 + axis]:
                        mask[axis] = False
        control = ControlConfig(
            tuple(mask),
            timeout,
            params.acceleration_limits,
            params.acceleration_gains,
            params.deceleration_limits,
            params.deceleration_gains,
        )
    return LocalizerConfig(
        sensors=sensors,
        filter_type=params.filter_type,
        alpha=params.alpha,
        kappa=params.kappa,
        beta=params.beta,
        frequency=params.frequency,
        sensor_timeout=params.sensor_timeout,
        two_d_mode=params.two_d_mode,
        predict_to_current_time=params.predict_to_current_time,
        smooth_lagged_data=params.smooth_lagged_data,
        history_length=params.history_length,
        process_noise_covariance=params.process_noise_covariance,
        initial_estimate_covariance=params.initial_estimate_covariance,
        initial_state=params.initial_state,
        dynamic_process_noise_covariance=params.dynamic_process_noise_covariance,
        control=control,
        gravitational_acceleration=params.gravitational_acceleration,
        world_frame=params.world_frame,
        base_link_frame=params.base_link_frame,
        base_link_frame_output=params.base_link_frame_output,
        odom_frame=params.odom_frame,
        map_frame=params.map_frame,
        permit_corrected_publication=params.permit_corrected_publication,
        rl_differential_covariance=rl_differential_covariance,
        rl_ukf_correction=rl_ukf_correction,
    )


class _Collector:
    """Keeps the published states compactly (stamp, x, pose and twist covariance blocks)."""

    def __init__(self) -> None:
        self.stamps: list[float] = []
        self.states: list[np.ndarray] = []
        self.pose_covs: list[np.ndarray] = []
        self.twist_covs: list[np.ndarray] = []
        self.frames = ("", "")

    def __call__(self, output: CoreOutput) -> None:
        out = output.state
        if not (np.all(np.isfinite(out.state)) and math.isfinite(out.stamp_s)):
            return  # never write a non-finite state (the filter refuses them; belt and braces)
        self.stamps.append(out.stamp_s)
        self.states.append(out.state)
        self.pose_covs.append(out.covariance[0:6, 0:6].copy())
        self.twist_covs.append(out.covariance[6:12, 6:12].copy())
        self.frames = (out.frame_id, out.child_frame_id)

    def records(self) -> list[OdometrySample]:
        """The published states as ``nav_msgs/Odometry`` samples (pose in the world frame)."""
        return [
            OdometrySample(
                stamp_s=t,
                frame_id=self.frames[0],
                child_frame_id=self.frames[1],
                position_xyz=x[0:3],
                quat_xyzw=quat_from_rpy(*x[3:6]),
                pose_cov=pc,
                linear_velocity=x[6:9],
                angular_velocity=x[9:12],
                twist_cov=tc,
            )
            for t, x, pc, tc in zip(
                self.stamps, self.states, self.pose_covs, self.twist_covs, strict=True
            )
        ]

    def trajectory(self, name: str) -> Trajectory:
        states = np.array(self.states).reshape(-1, 15)
        quats = np.array([quat_from_rpy(*x[3:6]) for x in states]).reshape(-1, 4)
        return Trajectory(
            np.array(self.stamps), states[:, 0:3], quats, name=name, frame_id=self.frames[0]
        )


def run_fuse(
    request: FuseRequest, on_progress: Callable[[float, float], None] | None = None
) -> FuseOutcome:
    """Fuse the bags' sensor topics with the configured filter and write the outputs.

    Args:
        request: inputs and outputs.
        on_progress: called now and then with (seconds of bag time done, total seconds).

    An interrupt (Ctrl-C, SIGTERM) stops the reading: the states published until then are
    written, and the outcome says ``interrupted``.

    Raises:
        InputError: bad parameters, a missing bag or topic, or an output that exists (without
            ``overwrite``), is an input, or cannot be written; all checked before any fusing.
    """
    check_outputs(
        request.outputs(), [*request.bag_paths, request.params_path], overwrite=request.overwrite
    )
    params = read_rl_params(request.params_path, request.node, strict=request.strict)
    config = localizer_config_from_params(
        params, request.rl_differential_covariance, request.rl_ukf_correction
    )
    if not config.sensors:
        raise InputError("no sensor inputs configured", path=request.params_path)
    transforms = read_static_transforms(request.bag_paths) + list(request.static_transforms)
    collector = _Collector()
    warnings = [f"{request.params_path}: {warning}" for warning in params.warnings]
    core = StreamCore(config, transforms, on_output=collector, warn=warnings.append)
    start_s, end_s = bag_time_range(request.bag_paths)
    total = max(end_s - start_s, 0.0)
    last_report = -math.inf
    topics = [s.topic for s in config.sensors]
    stop = interrupts.StopEarly(lambda: True)  # the states so far are always worth writing
    with stop:
        for message in read_sensor_messages(request.bag_paths, topics):
            core.feed(message.topic, message.sample, message.receive_s)
            if on_progress is not None and message.receive_s - last_report >= 0.5:
                last_report = message.receive_s
                on_progress(message.receive_s - start_s, total)
    with interrupts.deferred():
        final = core.finish()
        if on_progress is not None and not stop.interrupted:
            on_progress(total, total)
        if request.tum_path is not None and collector.stamps:
            write_tum(
                collector.trajectory(Path(request.tum_path).stem),
                request.tum_path,
                replace=request.overwrite,
            )
        if request.out_bag is not None:
            with BagWriter(
                Path(request.out_bag), overwrite=request.overwrite, kind=bag_kind("fuse")
            ) as writer:
                for sample in collector.records():
                    writer.write(FILTERED_TOPIC, sample)
    position = None if final is None else tuple(float(v) for v in final.state[0:3])
    return FuseOutcome(
        node=params.node,
        filter_type=config.filter_type,
        counts=core.localizer.counts(),
        innovations=core.localizer.innovations(),
        outputs=len(collector.stamps),
        final_stamp_s=None if final is None else final.stamp_s,
        final_position=position,  # type: ignore[arg-type]
        warnings=warnings,
        tum_path=request.tum_path if collector.stamps else None,
        out_bag=request.out_bag,
        interrupted=stop.interrupted,
    )


STATIC_TF_FLAG = "--static-tf"


def static_transforms_from_words(words: Sequence[str]) -> tuple[list[Path], list[StaticTransform]]:
    """Split command-line words into bag paths and ``--static-tf`` transforms.

    Each ``--static-tf PARENT CHILD X Y Z YAW PITCH ROLL`` is read the way
    ``static_transform_publisher`` reads its positional arguments (``x y z yaw pitch roll
    frame_id child_frame_id``, here with the frames first): translation in metres, angles in
    radians, rotation ``Rz(yaw) Ry(pitch) Rx(roll)``; it gives ``T_parent_child``.

    Raises:
        InputError: a ``--static-tf`` with fewer than 8 words or non-numeric values.
    """
    bags: list[Path] = []
    transforms: list[StaticTransform] = []
    i = 0
    while i < len(words):
        if words[i] != STATIC_TF_FLAG:
            bags.append(Path(words[i]))
            i += 1
            continue
        spec = list(words[i + 1 : i + 9])
        if len(spec) != 8:
            raise InputError(
                f"{STATIC_TF_FLAG} needs PARENT CHILD X Y Z YAW PITCH ROLL, got {' '.join(spec)!r}",
                field=STATIC_TF_FLAG,
            )
        try:
            x, y, z, yaw, pitch, roll = (float(v) for v in spec[2:])
        except ValueError:
            raise InputError(
                f"{STATIC_TF_FLAG} {' '.join(spec)}: X Y Z YAW PITCH ROLL must be numbers",
                field=STATIC_TF_FLAG,
            ) from None
        transforms.append(
            StaticTransform(spec[0], spec[1], np.array([x, y, z]), quat_from_rpy(roll, pitch, yaw))
        )
        i += 9
    return bags, transforms
