"""``vinenav node``: the robot_localization YAML and command-line transforms → a checked setup.

Everything that can be wrong with the configuration is found here, before ROS starts: the same
parameter reading as ``vinenav fuse`` (:func:`vinenav.io.rl_params.read_rl_params`, giving the
:class:`~vinenav.filter_params.FilterParams` the stream core runs), and with ``publish_tf``
robot_localization's frame rules (:func:`vinenav.stream.core.check_frames`). The stages before
the filters (:class:`~vinenav.stream.core.Frontend`) are the same objects as ``vinenav wheel-odom``
and ``vinenav gnss`` run over a recording: :class:`WheelFrontend`
(:class:`~vinenav.odometry.wheel.WheelOdometry`, ``odometry/wheel``) and :class:`GnssFrontend`
(:class:`~vinenav.odometry.gnss.NavsatTransform`, navsat_transform semantics, ``odometry/gps``)
and, as ``vinenav vo``, :class:`~vinenav.pipeline.node_vo.VoFrontend` (``odometry/vo``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from vinenav.errors import InputError
from vinenav.filter_params import FilterParams
from vinenav.io.rl_params import filter_node_names, read_rl_params
from vinenav.odometry.config_files import read_navsat_config, read_vo_config, read_wheel_config
from vinenav.odometry.gnss import NavsatTransform
from vinenav.odometry.wheel import WheelOdometry
from vinenav.recording import GNSS_ODOM_TOPIC, SIM_TOPICS, WHEEL_ODOM_TOPIC
from vinenav.stream.core import Frontend, NodeSetup, check_frames
from vinenav.types import (
    ImuSample,
    JointStateSample,
    NavSatFixSample,
    OdometrySample,
    StaticTransform,
)


class WheelFrontend:
    """Wheel odometry (``odom → base_link``) from ``sensor_msgs/JointState``, as ``vinenav
    wheel-odom``: published on ``odometry/wheel``."""

    def __init__(self, odometry: WheelOdometry, joint_states_topic: str) -> None:
        self.label = "wheel odometry"
        self.inputs = {joint_states_topic: "joint_state"}
        self.output_topic = WHEEL_ODOM_TOPIC.lstrip("/")
        self.warnings: list[str] = []
        self.odometry = odometry
        self.published = 0

    def add_transform(self, tf: StaticTransform) -> None:
        """Wheel odometry uses no transform."""

    def feed(self, topic: str, sample: object) -> OdometrySample | None:
        """One joint state (other samples are ignored); the odometry at its stamp, or ``None``."""
        out = self.odometry.update(sample) if isinstance(sample, JointStateSample) else None
        self.published += out is not None
        return out

    def counts(self) -> dict[str, int | float]:
        """``published``, and ``skipped`` joint states (stamp not newer, or no finite data)."""
        return {"published": self.published, "skipped": self.odometry.skipped}


class GnssFrontend:
    """GNSS fixes to world-frame odometry (navsat_transform semantics, as ``vinenav gnss``): the
    IMU gives the heading, ``/tf_static`` the antenna's lever arm; published on ``odometry/gps``."""

    def __init__(self, navsat: NavsatTransform, fix_topic: str, imu_topic: str) -> None:
        self.label = "gnss odometry"
        self.inputs = {fix_topic: "navsatfix", imu_topic: "imu"}
        self.output_topic = GNSS_ODOM_TOPIC.lstrip("/")
        self.navsat = navsat
        self.warnings = navsat.warnings
        self.published = 0

    def add_transform(self, tf: StaticTransform) -> None:
        """A mount (``base_link → gps_link`` or ``base_link → imu_link``)."""
        self.navsat.add_transform(tf)

    def feed(self, topic: str, sample: object) -> OdometrySample | None:
        """An IMU sample (heading) or a fix; the odometry of a usable fix, else ``None``."""
        if isinstance(sample, ImuSample):
            self.navsat.feed_imu(sample)
            return None
        out = self.navsat.update(sample) if isinstance(sample, NavSatFixSample) else None
        self.published += out is not None
        return out

    def counts(self) -> dict[str, int | float]:
        """``published``, and the fixes by outcome (``used``, ``rejected_quality``, ``no_fix``,
        ``waiting_for_imu``… as :attr:`NavsatTransform.counts`)."""
        return {"published": self.published, **dict(sorted(self.navsat.counts.items()))}


@dataclass(frozen=True)
class NodeRequest:
    """What the live node runs.

    Attributes:
        params_path: robot_localization parameter YAML (ROS 1 flat or ROS 2 layout).
        nodes: the filter nodes of the YAML to run (none: every filter node it holds).
        static_transforms: ``T_parent_child`` given by the user (``/tf_static`` adds more).
        rl_differential_covariance, rl_ukf_correction: as ``vinenav fuse``'s options.
        publish_on_measurement: every filter publishes at each message's arrival, as with the
            YAML's ``publish_on_measurement: true`` (otherwise each filter's YAML decides).
        strict: unknown keys in the YAML are errors instead of warnings.
        wheel_params: wheel odometry parameters (``vinenav wheel-odom --params``): the node then
            turns ``/wheel/joint_states`` into ``odometry/wheel``.
        navsat_params: navsat_transform parameters (``vinenav gnss --params``): the node then
            turns ``/gps/fix`` (with ``/imu/data``'s heading) into ``odometry/gps``.
        vo_params: visual odometry parameters (:func:`~vinenav.odometry.config_files.
            read_vo_config`): the node then turns the RGB-D topics into ``odometry/vo``, the
            tracker in a worker process (:mod:`vinenav.pipeline.node_vo`).
    """

    params_path: Path
    nodes: Sequence[str] = ()
    static_transforms: Sequence[StaticTransform] = ()
    rl_differential_covariance: bool = False
    rl_ukf_correction: bool = False
    publish_on_measurement: bool = False
    strict: bool = False
    wheel_params: Path | None = None
    navsat_params: Path | None = None
    vo_params: Path | None = None


def frontends_of(request: NodeRequest) -> tuple[Frontend, ...]:
    """The stages before the filters that ``request`` asks for (wheel, GNSS, visual odometry;
    the visual odometry's worker is started by the node, :meth:`VoFrontend.start`).

    Raises:
        InputError: unreadable or bad parameter files (naming the file and field).
    """
    stages: list[Frontend] = []
    if request.wheel_params is not None:
        wheel = WheelOdometry(read_wheel_config(request.wheel_params))
        stages.append(WheelFrontend(wheel, SIM_TOPICS.joint_states))
    if request.navsat_params is not None:
        navsat = NavsatTransform(
            read_navsat_config(request.navsat_params), list(request.static_transforms)
        )
        stages.append(GnssFrontend(navsat, SIM_TOPICS.gnss, SIM_TOPICS.imu))
    if request.vo_params is not None:
        # (here: OpenCV and the tracker are imported only by a node that runs them)
        from vinenav.pipeline.node_vo import VoFrontend

        config = read_vo_config(request.vo_params)
        stages.append(VoFrontend(config, tuple(request.static_transforms)))
    return tuple(stages)


def prepare_node(request: NodeRequest) -> NodeSetup:
    """The node's setup from its request.

    Raises:
        InputError: bad parameters (see :func:`~vinenav.io.rl_params.read_rl_params`), a filter
            without sensors, or two filters reading one topic as different message types.
        StreamConfigError: with ``publish_tf``, frames robot_localization refuses.
    """
    names = list(request.nodes) or filter_node_names(request.params_path)
    filters: list[FilterParams] = []
    warnings: list[str] = []
    kinds: dict[str, str] = {}
    file_name = Path(request.params_path).name
    candidates: list[str | None] = list(names) if names else [None]
    for name in candidates:
        read = read_rl_params(request.params_path, name or None, strict=request.strict)
        params = replace(
            read,
            rl_differential_covariance=request.rl_differential_covariance,
            rl_ukf_correction=request.rl_ukf_correction,
            publish_on_measurement=read.publish_on_measurement or request.publish_on_measurement,
        )
        if not params.sensors:
            raise InputError(f"{params.node or 'the node'}: no sensor inputs configured",
                             path=request.params_path)  # fmt: skip
        for sensor in params.sensors:
            if kinds.setdefault(sensor.topic, sensor.kind) != sensor.kind:
                raise InputError(
                    f"topic {sensor.topic} is read as {kinds[sensor.topic]} and as {sensor.kind}",
                    path=request.params_path,
                )
        if params.publish_tf:
            check_frames(params)
        filters.append(params)
        prefix = f"{file_name}: {params.node}: " if len(names) > 1 else f"{file_name}: "
        warnings += [prefix + warning for warning in params.warnings]
    frontends = frontends_of(request)
    for stage in frontends:
        for topic, kind in stage.inputs.items():
            if kinds.setdefault(topic, kind) != kind:
                raise InputError(
                    f"topic {topic} is read as {kinds[topic]} and as {kind} ({stage.label})",
                    path=request.params_path,
                )
    return NodeSetup(
        filters=tuple(filters),
        transforms=tuple(request.static_transforms),
        warnings=tuple(warnings),
        frontends=frontends,
    )
