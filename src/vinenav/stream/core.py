"""The streaming core: one robot_localization filter node without a transport.

:class:`StreamCore` takes :mod:`vinenav.types` samples in the order they arrive (``feed``), runs
the :class:`~vinenav.fusion.localizer.Localizer`'s cycles as the arrival clock advances
(``tick`` as the clock passes them, or ``on_timer`` at a live node's timer events; with the
filter's ``publish_on_measurement``, also one at each message's arrival, inside ``feed``) and
hands every published state to ``on_output`` as a :class:`CoreOutput`: the filtered odometry
and, with ``publish_tf``, the transform robot_localization would broadcast:

* ``world_frame == odom_frame``: ``odom → base_link`` (``T_odom_base``, the filtered pose);
* ``world_frame == map_frame``: ``map → odom``, ``T_map_odom = T_map_base · T_odom_base⁻¹``, with
  ``T_odom_base`` the one given to :meth:`StreamCore.feed_odom_transform` (from ``/tf``, or a
  local filter in the same process) whose stamp is nearest the state's (of the last
  :data:`ODOM_TRANSFORMS_KEPT`; robot_localization looks it up in tf at the stamp).

Bad live input never stops the core; each kind is reported once per sensor through ``warn`` and
counted (:data:`BAD_INPUT_KINDS`, in :meth:`StreamCore.diagnostics`):

* ``nan_covariance``: a covariance holding NaN (the filter drops those components);
* ``stamp_backwards``: a stamp older than (or equal to) the sensor's previous one (dropped);
* ``leading_slash_frame``: a frame id starting with '/' (tf2 refuses those; it is stripped);
* ``stopped``: no message for ``silence_s`` seconds of arrival time (counted once per silence).

Times are float seconds on the arrival clock (ROS time, simulated under ``/use_sim_time``).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np

from vinenav.errors import VinenavError
from vinenav.filter_params import FilterParams
from vinenav.fusion.localizer import FilteredState, Localizer
from vinenav.fusion.model import Array
from vinenav.fusion.prepare import Sample
from vinenav.geometry import quat_from_rpy, rotation_from_quat, rpy_from_rotation
from vinenav.recording import normalise_frame
from vinenav.types import ImuSample, OdometrySample, PoseSample, StaticTransform, TwistSample

ODOM_TRANSFORMS_KEPT = 200
"""How many recent ``odom → base_link`` transforms are kept to match a state's stamp."""
BAD_INPUT_KINDS = ("nan_covariance", "stamp_backwards", "leading_slash_frame", "stopped")
"""The kinds of bad live input the core counts per sensor."""

_BAD_INPUT_TEXT = {
    "nan_covariance": "a covariance holds NaN: those components are not fused",
    "stamp_backwards": "a stamp is not newer than the previous one: message dropped",
    "leading_slash_frame": "a frame id starts with '/' (tf2 refuses it): the '/' is stripped",
    "stopped": "no message for {silence:g} s: the filter predicts without it",
}


class StreamConfigError(VinenavError, ValueError):
    """Frames that robot_localization would refuse to publish a transform for."""


@dataclass(frozen=True, eq=False)
class StampedTransform:
    """A transform ``T_parent_child`` at a time (a ``/tf`` entry).

    Attributes:
        stamp_s: seconds; parent_frame, child_frame: frame ids.
        translation_xyz: (3,) child origin in the parent, metres; quat_xyzw: (4,) orientation.
    """

    stamp_s: float
    parent_frame: str
    child_frame: str
    translation_xyz: Array
    quat_xyzw: Array


@dataclass(frozen=True, eq=False)
class CoreOutput:
    """One published state and the transform to broadcast with it (``None``: none)."""

    state: FilteredState
    transform: StampedTransform | None


@dataclass
class SensorHealth:
    """Bad-input counts of one sensor and when it was last heard from (arrival clock, s)."""

    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(BAD_INPUT_KINDS, 0))
    last_arrival_s: float = -math.inf
    silent: bool = False


@dataclass(frozen=True)
class SensorDiagnostics:
    """One sensor's status: ``level`` 0 (OK) or 1 (WARN), a message, and every count by name
    (the filter's :class:`~vinenav.fusion.localizer.SensorStats` and :data:`BAD_INPUT_KINDS`)."""

    name: str
    topic: str
    level: int
    message: str
    values: dict[str, int]


def check_frames(config: FilterParams) -> None:
    """robot_localization's frame rules for publishing a transform.

    Raises:
        StreamConfigError: map, odom and base_link frames not all different, or a world frame
            that is neither the map nor the odom frame.
    """
    frames = (config.map_frame, config.odom_frame, config.base_link_frame)
    if len(set(frames)) != 3:
        raise StreamConfigError(
            f"map_frame, odom_frame and base_link_frame must differ, got {', '.join(frames)}"
        )
    if config.world_frame not in (config.map_frame, config.odom_frame):
        raise StreamConfigError(
            f"world_frame {config.world_frame!r} must be map_frame ({config.map_frame!r}) or "
            f"odom_frame ({config.odom_frame!r})"
        )


def _has_slash(sample: Sample) -> bool:
    child = sample.child_frame_id if isinstance(sample, OdometrySample) else ""
    return sample.frame_id.startswith("/") or child.startswith("/")


def _covariances(sample: Sample) -> tuple[Array, ...]:
    if isinstance(sample, ImuSample):
        return (
            sample.orientation_cov,
            sample.angular_velocity_cov,
            sample.linear_acceleration_cov,
        )
    if isinstance(sample, OdometrySample):
        return (sample.pose_cov, sample.twist_cov)
    if isinstance(sample, TwistSample):
        return (sample.twist_cov,)
    return (sample.pose_cov,)


class Frontend(Protocol):
    """A stage before the filters, as robot_localization's navsat_transform beside its EKFs:
    raw sensor samples in, odometry out (published on ``output_topic``, where a filter of the
    node reads it like any other topic).

    Attributes:
        label: the stage's name in logs.
        inputs: topic -> message kind (``joint_state``, ``navsatfix``, ``imu``, ``image``,
            ``camera_info``) it reads.
        output_topic: the ROS name of its ``nav_msgs/Odometry`` (relative, as robot_localization's).
        warnings: texts about its input, appended as they arise (logged once each).
    """

    label: str
    inputs: dict[str, str]
    output_topic: str
    warnings: list[str]

    def add_transform(self, tf: StaticTransform) -> None:
        """A static transform ``T_parent_child`` (from ``/tf_static`` or the command line)."""

    def feed(self, topic: str, sample: object) -> OdometrySample | None:
        """One input sample of ``topic``; the odometry to publish, or ``None``."""

    def counts(self) -> dict[str, int | float]:
        """Its counts for ``/diagnostics`` (``published`` and the stage's own, by name)."""


@runtime_checkable
class WorkerFrontend(Frontend, Protocol):
    """A front-end whose work runs in a worker process (the node's visual odometry): ``feed``
    hands the work over and returns ``None``; the results come back later.

    The node calls :meth:`start` before subscribing, :meth:`wait` from a thread of its own (it
    blocks, touching nothing the callbacks use), then :meth:`outputs_of` under its lock with
    what :meth:`wait` returned, and :meth:`close` when it stops.
    """

    def start(self, timeout_s: float = 60.0) -> None:
        """Start the worker and wait until it is ready."""

    def wait(self, timeout_s: float) -> list[Any]:
        """The worker's results since the last call, waiting up to ``timeout_s`` for one."""

    def outputs_of(self, results: list[Any]) -> list[OdometrySample]:
        """The odometry to publish for ``results`` (the front-end's warnings may grow)."""

    def reject(self, topic: str, reason: str) -> None:
        """A message of ``topic`` that could not be converted to a sample."""

    def close(self) -> None:
        """Stop the worker."""


@dataclass(frozen=True)
class NodeSetup:
    """Everything the node runs with, read and checked before ROS starts.

    Attributes:
        filters: the filters' parameters, one :class:`StreamCore` each (its node name in the
            YAML in ``node``, ``""`` for ROS 1 flat parameters; it broadcasts its transform with
            ``publish_tf``). Several: the dual-EKF pattern, a local ``odom`` filter feeding its
            ``odom → base_link`` to a global ``map`` one.
        transforms: static transforms given on the command line (``T_parent_child``).
        warnings: texts about the configuration, logged once at start.
        name: the node's default name (a ROS 1 ``__name:=`` overrides it).
        frontends: stages before the filters (wheel, GNSS and visual odometry) whose outputs the
            filters may read.
    """

    filters: tuple[FilterParams, ...]
    transforms: Sequence[StaticTransform] = ()
    warnings: Sequence[str] = field(default_factory=tuple)
    name: str = "vinenav_node"
    frontends: tuple[Frontend, ...] = ()


class StreamCore:
    """One filter node: samples in, :class:`CoreOutput` s out (see the module docstring).

    Args:
        config: the filter's settings.
        transforms: static transforms ``T_parent_child`` (more with :meth:`add_transform`).
        publish_tf: compute the transform of each output (robot_localization's ``publish_tf``).
        on_output: receives each output.
        warn: receives warning texts (each bad-input kind once per sensor).
        silence_s: arrival-clock seconds without a message after which a sensor counts as stopped.
        timer_period_s: live: the period (s) of the timer calling :meth:`on_timer`; ``None``: a
            replay driven by :meth:`tick` (see :class:`~vinenav.fusion.localizer.Localizer`).

    Raises:
        StreamConfigError: with ``publish_tf``, frames robot_localization refuses
            (:func:`check_frames`).
    """

    def __init__(
        self,
        config: FilterParams,
        transforms: Iterable[StaticTransform] = (),
        *,
        publish_tf: bool = False,
        on_output: Callable[[CoreOutput], None] | None = None,
        warn: Callable[[str], None] | None = None,
        silence_s: float = 1.0,
        timer_period_s: float | None = None,
    ) -> None:
        if publish_tf:
            check_frames(config)
        self.config = config
        self.publish_tf = publish_tf
        self.silence_s = silence_s
        self._on_output = on_output
        self._warn = warn or (lambda _text: None)
        self.localizer = Localizer(
            config,
            (self._clean_static(t) for t in transforms),
            self._publish,
            self._warn,
            timer_period_s=timer_period_s,
        )
        self.health: dict[str, SensorHealth] = {s.name: SensorHealth() for s in config.sensors}
        self._warned: set[tuple[str, str]] = set()
        self._odom_base: deque[StampedTransform] = deque(maxlen=ODOM_TRANSFORMS_KEPT)
        self._warned_no_odom_tf = False

    # --- input ---------------------------------------------------------------------------------
    @property
    def topics(self) -> list[str]:
        """The topics the configured sensors read, in configuration order, each once."""
        return list(dict.fromkeys(s.topic for s in self.config.sensors))

    def kind_of(self, topic: str) -> str:
        """The message kind (``odom``, ``imu``, ``pose``, ``twist``) of a configured topic."""
        return next(s.kind for s in self.config.sensors if s.topic == topic)

    def add_transform(self, tf: StaticTransform) -> None:
        """Add a static transform (e.g. one received on ``/tf_static``)."""
        self.localizer.add_transform(self._clean_static(tf))

    def feed_odom_transform(self, tf: StampedTransform) -> None:
        """An ``odom → base_link`` (needed to publish ``map → odom``), in stamp order."""
        self._odom_base.append(tf)

    def feed(self, topic: str, sample: Sample, receive_s: float) -> None:
        """Feed one message of ``topic`` that arrived at ``receive_s`` (s) to its sensors; with
        ``publish_on_measurement`` the state with it is published before this returns."""
        sensors = self.localizer.by_topic.get(topic, ())
        if not sensors:
            return
        if _has_slash(sample):
            for s in sensors:
                self._count(s.name, "leading_slash_frame")
            sample = self._without_slash(sample)
        nan_cov = any(bool(np.isnan(c).any()) for c in _covariances(sample))
        for s in sensors:
            health = self.health[s.name]
            health.last_arrival_s = max(health.last_arrival_s, receive_s)
            health.silent = False
            if nan_cov:
                self._count(s.name, "nan_covariance")
            stats = self.localizer.stats[s.name]
            before = stats.stale + stats.duplicate
            self.localizer.feed(s.name, sample, receive_s)
            if stats.stale + stats.duplicate > before:
                self._count(s.name, "stamp_backwards")
        self.localizer.on_arrival(receive_s)

    def set_pose(self, pose: PoseSample, now_s: float) -> None:
        """robot_localization's ``set_pose`` (see :meth:`Localizer.set_pose`)."""
        if pose.frame_id.startswith("/"):
            pose = replace(pose, frame_id=normalise_frame(pose.frame_id))
        self.localizer.set_pose(pose, now_s)

    def tick(self, now_s: float) -> None:
        """Run the filter cycles due before ``now_s`` and notice sensors that went silent."""
        self.localizer.advance(now_s)
        self._notice_silence(now_s)

    def on_timer(self, now_s: float) -> None:
        """A live timer event (the node's cycle timer, of the core's ``timer_period_s``): the
        cycle due at it runs at ``now_s`` (:meth:`Localizer.on_timer`); silent sensors are
        noticed."""
        self.localizer.on_timer(now_s)
        self._notice_silence(now_s)

    def _notice_silence(self, now_s: float) -> None:
        for name, health in self.health.items():
            silent_for = now_s - health.last_arrival_s
            if math.isfinite(silent_for) and silent_for > self.silence_s and not health.silent:
                health.silent = True
                self._count(name, "stopped")

    def finish(self) -> FilteredState | None:
        """End of input (a replay): fuse what is queued, publish, return the latest state."""
        return self.localizer.finish()

    # --- output --------------------------------------------------------------------------------
    def diagnostics(self) -> list[SensorDiagnostics]:
        """Every sensor's status and counts (``/diagnostics``)."""
        out = []
        counts = self.localizer.counts()
        for sensor in self.config.sensors:
            health = self.health[sensor.name]
            bad = [k for k in BAD_INPUT_KINDS if health.counts[k]]
            message = (
                "silent"
                if health.silent
                else "receiving"
                if counts[sensor.name]["messages"]
                else "no data yet"
            )
            if bad:
                message += "; bad input: " + ", ".join(bad)
            out.append(
                SensorDiagnostics(
                    sensor.name,
                    sensor.topic,
                    int(bool(bad) or health.silent),
                    message,
                    counts[sensor.name] | health.counts,
                )
            )
        return out

    def _publish(self, state: FilteredState) -> None:
        if self._on_output is not None:
            self._on_output(CoreOutput(state, self._transform(state) if self.publish_tf else None))

    def _transform(self, state: FilteredState) -> StampedTransform | None:
        """The transform to broadcast with ``state`` (module docstring), ``None`` when unknown."""
        config = self.config
        position = state.state[0:3].copy()
        if config.world_frame == config.odom_frame:
            return StampedTransform(
                state.stamp_s, config.odom_frame, state.child_frame_id, position, state.quat_xyzw
            )
        if not self._odom_base:
            if not self._warned_no_odom_tf:
                self._warned_no_odom_tf = True
                self._warn(
                    f"no {config.odom_frame} -> {config.base_link_frame} transform received yet: "
                    f"{config.map_frame} -> {config.odom_frame} is not published until one arrives"
                )
            return None
        odom_base = min(self._odom_base, key=lambda tf: abs(tf.stamp_s - state.stamp_s))
        R_map_base = rotation_from_quat(state.quat_xyzw)
        R_odom_base = rotation_from_quat(odom_base.quat_xyzw)
        R_map_odom = R_map_base @ R_odom_base.T
        t_map_odom = position - R_map_odom @ np.asarray(odom_base.translation_xyz, dtype=float)
        quat = quat_from_rpy(*rpy_from_rotation(R_map_odom))
        return StampedTransform(
            state.stamp_s, config.map_frame, config.odom_frame, t_map_odom, quat
        )

    # --- helpers -------------------------------------------------------------------------------
    def _count(self, sensor: str, kind: str) -> None:
        self.health[sensor].counts[kind] += 1
        if (sensor, kind) not in self._warned:
            self._warned.add((sensor, kind))
            topic = self.localizer.sensors[sensor].topic
            text = _BAD_INPUT_TEXT[kind].format(silence=self.silence_s)
            self._warn(f"{sensor} ({topic}): {text} (said once; counted in the diagnostics)")

    @staticmethod
    def _without_slash(sample: Sample) -> Sample:
        if isinstance(sample, OdometrySample):
            return replace(
                sample,
                frame_id=normalise_frame(sample.frame_id),
                child_frame_id=normalise_frame(sample.child_frame_id),
            )
        return replace(sample, frame_id=normalise_frame(sample.frame_id))

    @staticmethod
    def _clean_static(tf: StaticTransform) -> StaticTransform:
        if tf.parent_frame.startswith("/") or tf.child_frame.startswith("/"):
            return replace(
                tf,
                parent_frame=normalise_frame(tf.parent_frame),
                child_frame=normalise_frame(tf.child_frame),
            )
        return tf
