"""``vinenav fuse``: run a robot_localization-configured filter over recorded bags.

Reads the parameter YAML into a :class:`~vinenav.filter_params.FilterParams`
(:mod:`vinenav.io.rl_params`), the sensor topics and ``/tf_static`` of the bags
(:mod:`vinenav.io.rosbag.read`), feeds the messages in record order to the
:class:`~vinenav.stream.core.StreamCore` (the core the live ``vinenav node`` runs), and writes
the published states (:meth:`~vinenav.fusion.localizer.FilteredState.odometry`) as a TUM
trajectory and/or ``/odometry/filtered`` (``nav_msgs/Odometry`` with covariances) in a rosbag2
MCAP directory.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from vinenav import interrupts
from vinenav.errors import InputError
from vinenav.filter_params import FilterParams
from vinenav.io.rl_params import read_rl_params
from vinenav.io.rosbag.read import (
    bag_time_range,
    list_topics,
    read_sensor_messages,
    read_static_transforms,
)
from vinenav.io.rosbag.write import BagWriter
from vinenav.io.trajectories import write_tum
from vinenav.output_files import Output, bag_kind, check_outputs
from vinenav.recording import FILTERED_TOPIC
from vinenav.stream.core import CoreOutput, StreamCore
from vinenav.types import OdometrySample, StaticTransform, Trajectory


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
        remap: ``(from, to)`` topic pairs applied to the parameter file's sensor topics (ROS
            remapping: a filter written for ``/imu/data`` reads the robot's ``/imu/raw``);
            relative names resolve in the root namespace, as ``rosbag play`` publishes them.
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
    remap: tuple[tuple[str, str], ...] = ()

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


def resolved_topic(name: str) -> str:
    """A topic name as a node in the root namespace resolves it (a bag's names are absolute):
    ``example/odom`` is ``/example/odom``."""
    return name if name.startswith("/") else f"/{name}"


def remapped(params: FilterParams, remap: dict[str, str]) -> FilterParams:
    """``params`` with every sensor topic resolved (:func:`resolved_topic`) and each one that
    ``remap`` names replaced (ROS remapping rules: names compared once resolved, applied once)."""
    table = {resolved_topic(a): resolved_topic(b) for a, b in remap.items()}
    sensors = tuple(
        replace(s, topic=table.get(resolved_topic(s.topic), resolved_topic(s.topic)))
        for s in params.sensors
    )
    return replace(params, sensors=sensors)


def _check_topics(config: FilterParams, request: FuseRequest) -> None:
    """Every sensor topic is in the recording, else one line naming the sensor and what the
    recording has (the words that remap it)."""
    types = list_topics(request.bag_paths)
    for sensor in config.sensors:
        if sensor.topic not in types:
            listed = ", ".join(f"{t} ({m})" for t, m in types.items())
            raise InputError(
                f"{sensor.topic} is not in the recording (its topics: {listed}); remap it with "
                f"{sensor.topic}:=TOPIC after the bag, as for a ROS node",
                path=request.params_path,
                field=sensor.name,
            )


class _Collector:
    """Keeps the published states as ``nav_msgs/Odometry`` samples (without the rest of ``P``)."""

    def __init__(self) -> None:
        self.records: list[OdometrySample] = []

    def __call__(self, output: CoreOutput) -> None:
        out = output.state
        if not (np.all(np.isfinite(out.state)) and math.isfinite(out.stamp_s)):
            return  # never write a non-finite state (the filter refuses them; belt and braces)
        self.records.append(out.odometry())

    def trajectory(self, name: str) -> Trajectory:
        """The published poses (in the world frame) as a trajectory."""
        return Trajectory(
            np.array([r.stamp_s for r in self.records]),
            np.array([r.position_xyz for r in self.records]).reshape(-1, 3),
            np.array([r.quat_xyzw for r in self.records]).reshape(-1, 4),
            name=name,
            frame_id=self.records[-1].frame_id if self.records else "",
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
    config = replace(
        remapped(
            read_rl_params(request.params_path, request.node, strict=request.strict),
            dict(request.remap),
        ),
        rl_differential_covariance=request.rl_differential_covariance,
        rl_ukf_correction=request.rl_ukf_correction,
    )
    if not config.sensors:
        raise InputError("no sensor inputs configured", path=request.params_path)
    _check_topics(config, request)
    transforms = read_static_transforms(request.bag_paths) + list(request.static_transforms)
    collector = _Collector()
    warnings = [f"{request.params_path}: {warning}" for warning in config.warnings]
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
        if request.tum_path is not None and collector.records:
            write_tum(
                collector.trajectory(Path(request.tum_path).stem),
                request.tum_path,
                replace=request.overwrite,
            )
        if request.out_bag is not None:
            with BagWriter(
                Path(request.out_bag), overwrite=request.overwrite, kind=bag_kind("fuse")
            ) as writer:
                for sample in collector.records:
                    writer.write(FILTERED_TOPIC, sample)
    position = None if final is None else tuple(float(v) for v in final.state[0:3])
    return FuseOutcome(
        node=config.node,
        filter_type=config.filter_type,
        counts=core.localizer.counts(),
        innovations=core.localizer.innovations(),
        outputs=len(collector.records),
        final_stamp_s=None if final is None else final.stamp_s,
        final_position=position,  # type: ignore[arg-type]
        warnings=warnings,
        tum_path=request.tum_path if collector.records else None,
        out_bag=request.out_bag,
        interrupted=stop.interrupted,
    )
