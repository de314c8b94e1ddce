"""ROS 1 messages to and from :mod:`vinenav.types` (no ``rospy``: genpy message classes only).

Stamps are float seconds (``secs + nsecs·1e-9``, correctly rounded) in, integer nanoseconds out;
covariances are the messages' row-major 6x6 / 3x3 arrays as matrices. Frames are the messages'.
Reading maps the fields as a bag's are read (:class:`vinenav.io.rosbag.fields.SampleReader`),
with ``genpy`` stamps and the frame ids as received.
Every sample the simulator records becomes the ROS 1 message of the same ROS 2 type the bag holds
(:func:`message_from_sample`, built by the bag writer's own
:class:`~vinenav.io.rosbag.builder.MessageBuilder`: a monocular ``CameraInfo`` with R = I and
P = [K 0], a fix's GGA quality as its ``status``, images in the machine's byte order without row
padding).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from functools import cache
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from genpy import Time
from geometry_msgs.msg import (
    PoseWithCovarianceStamped,
    TransformStamped,
    TwistWithCovarianceStamped,
)
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import (
    CameraInfo,
    Image,
    Imu,
    JointState,
    NavSatFix,
)
from tf2_msgs.msg import TFMessage

from vinenav.fusion.localizer import FilteredState
from vinenav.fusion.prepare import Sample
from vinenav.io.rosbag.builder import MessageBuilder
from vinenav.io.rosbag.fields import SampleReader, quaternion, vector
from vinenav.io.rosbag.msgtypes import MSGTYPE_OF_SAMPLE
from vinenav.io.rosbag.time import NS_PER_S, nanoseconds_from_seconds, seconds_from_time
from vinenav.stream.core import SensorDiagnostics, StampedTransform
from vinenav.types import (
    CameraInfoSample,
    ImageSample,
    JointStateSample,
    NavSatFixSample,
    PoseSample,
    StaticTransform,
)

MESSAGE_CLASSES: dict[str, Any] = {
    "odom": Odometry,
    "imu": Imu,
    "pose": PoseWithCovarianceStamped,
    "twist": TwistWithCovarianceStamped,
    "joint_state": JointState,
    "navsatfix": NavSatFix,
    "image": Image,
    "camera_info": CameraInfo,
}
"""The ROS 1 message class each sensor kind subscribes to (the last four: the node's front-ends)."""


def seconds_from_stamp(stamp: Any) -> float:
    """Float seconds of a ``genpy.Time`` (the float64 nearest to ``secs + nsecs·1e-9``)."""
    return seconds_from_time(stamp.secs, stamp.nsecs)


def stamp_from_seconds(stamp_s: float) -> Time:
    """A ``genpy.Time`` of float seconds (the bag writer's rounding to the nanosecond,
    :func:`~vinenav.io.rosbag.time.nanoseconds_from_seconds`).

    Raises:
        InputError: a stamp that is not finite.
    """
    secs, nsecs = divmod(nanoseconds_from_seconds(stamp_s), NS_PER_S)
    return Time(secs, nsecs)


_LIVE = SampleReader(stamp_s=seconds_from_stamp, frame=str)
"""Messages as the node receives them: frame ids as sent (the stream core counts a leading '/')."""

LiveSample = Sample | JointStateSample | NavSatFixSample | ImageSample | CameraInfoSample
"""What the node's subscribers read: the filters' samples and the front-ends' inputs."""

SAMPLE_READERS: dict[str, Callable[[Any], LiveSample]] = {
    "odom": _LIVE.odometry,
    "imu": _LIVE.imu,
    "pose": _LIVE.pose,
    "twist": _LIVE.twist,
    "joint_state": _LIVE.joint_state,
    "navsatfix": _LIVE.navsatfix,
    "image": _LIVE.image,
    "camera_info": _LIVE.camera_info,
}
"""Sensor kind (:data:`MESSAGE_CLASSES`) -> its reader."""


def sample_from_message(kind: str, msg: Any) -> LiveSample:
    """The vinenav sample of one message of sensor kind ``kind`` (see :data:`MESSAGE_CLASSES`).

    Raises:
        InputError: an image whose encoding or layout cannot be read.
    """
    return SAMPLE_READERS[kind](msg)


def pose_from_message(msg: PoseWithCovarianceStamped) -> PoseSample:
    """A ``geometry_msgs/PoseWithCovarianceStamped`` (a sensor's, or ``set_pose``)."""
    return _LIVE.pose(msg)


def transforms_from_message(msg: TFMessage) -> list[StampedTransform]:
    """Every transform of a ``tf2_msgs/TFMessage`` (``/tf`` or ``/tf_static``)."""
    return [
        StampedTransform(
            seconds_from_stamp(tf.header.stamp),
            tf.header.frame_id,
            tf.child_frame_id,
            vector(tf.transform.translation),
            quaternion(tf.transform.rotation),
        )
        for tf in msg.transforms
    ]


def static_from_stamped(tf: StampedTransform) -> StaticTransform:
    """The same transform without its stamp."""
    return StaticTransform(tf.parent_frame, tf.child_frame, tf.translation_xyz, tf.quat_xyzw)


def odometry_message(state: FilteredState) -> Odometry:
    """``nav_msgs/Odometry`` of a filtered state (pose in the world frame, twist in the body's)."""
    msg = Odometry()
    msg.header.stamp = stamp_from_seconds(state.stamp_s)
    msg.header.frame_id = state.frame_id
    msg.child_frame_id = state.child_frame_id
    x = state.state
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z = (float(v) for v in x[0:3])
    q.x, q.y, q.z, q.w = (float(v) for v in state.quat_xyzw)
    msg.pose.covariance = [float(v) for v in state.covariance[0:6, 0:6].ravel()]
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z = (float(v) for v in x[6:9])
    ang.x, ang.y, ang.z = (float(v) for v in x[9:12])
    msg.twist.covariance = [float(v) for v in state.covariance[6:12, 6:12].ravel()]
    return msg


def tf_message(tf: StampedTransform) -> TFMessage:
    """A ``tf2_msgs/TFMessage`` holding one transform."""
    out = TransformStamped()
    out.header.stamp = stamp_from_seconds(tf.stamp_s)
    out.header.frame_id = tf.parent_frame
    out.child_frame_id = tf.child_frame
    t, r = out.transform.translation, out.transform.rotation
    t.x, t.y, t.z = (float(v) for v in tf.translation_xyz)
    r.x, r.y, r.z, r.w = (float(v) for v in tf.quat_xyzw)
    return TFMessage(transforms=[out])


def diagnostics_message(
    node_name: str,
    stamp_s: float,
    filters: Sequence[tuple[str, Sequence[SensorDiagnostics], int, dict[str, int]]],
    stages: Sequence[tuple[str, str, dict[str, int | float]]] = (),
) -> DiagnosticArray:
    """``diagnostic_msgs/DiagnosticArray``: per filter (label, its sensors, states published,
    its switches' counts: ``enabled``, ``processing``, ``ignored_while_off``, ``set_pose_calls``)
    one status for the filter and one per sensor (its counts as key-values); per front-end
    (label, output topic, counts with ``published``) one status."""
    msg = DiagnosticArray()
    msg.header.stamp = stamp_from_seconds(stamp_s)
    for label, topic, counts in stages:
        state = "publishing" if counts.get("published") else "no output yet"
        msg.status.append(
            DiagnosticStatus(
                level=DiagnosticStatus.OK,
                name=f"{node_name}: {label}",
                message=f"{topic}: {state}",
                hardware_id="none",
                values=[KeyValue(k, str(v)) for k, v in counts.items()],
            )
        )
    prefix = len(filters) > 1
    for label, sensors, published, switches in filters:
        name = f"{node_name}: {label}: " if prefix else f"{node_name}: "
        state = "publishing" if published else "waiting for a first measurement"
        if not switches.get("enabled", 1):
            state = "disabled at startup: waiting for its enable service"
        elif not switches.get("processing", 1):
            state += "; measurement processing toggled off (the state holds)"
        msg.status.append(
            DiagnosticStatus(
                level=DiagnosticStatus.OK,
                name=name + "filter",
                message=state,
                hardware_id="none",
                values=[KeyValue("published_states", str(published))]
                + [KeyValue(k, str(v)) for k, v in switches.items()],
            )
        )
        for s in sensors:
            msg.status.append(
                DiagnosticStatus(
                    level=DiagnosticStatus.WARN if s.level else DiagnosticStatus.OK,
                    name=name + s.name,
                    message=f"{s.topic}: {s.message}",
                    hardware_id="none",
                    values=[KeyValue(k, str(v)) for k, v in s.values.items()],
                )
            )
    return msg


# --- samples to messages (what the live simulator publishes) -------------------------------------


@cache
def message_class(msgtype: str) -> Any:
    """The genpy class of a message type spelled the ROS 2 way (``sensor_msgs/msg/Imu``)."""
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class _Ros1Kit:
    """genpy messages: lists for arrays, bytes for image data, ``genpy.Time`` stamps."""

    camera_matrices = ("D", "K", "R", "P")

    def new(self, msgtype: str, **fields: Any) -> Any:
        return message_class(msgtype)(**fields)

    def time(self, stamp_s: float) -> Time:
        return stamp_from_seconds(stamp_s)

    def array(self, values: np.ndarray) -> list[float]:
        return list(values.tolist())

    def data(self, data: np.ndarray) -> bytes:
        return data.tobytes()


_BUILDER = MessageBuilder(_Ros1Kit())

MESSAGE_CLASS_OF_SAMPLE: dict[type, Any] = {
    sample_type: message_class(msgtype) for sample_type, msgtype in MSGTYPE_OF_SAMPLE.items()
}
"""The ROS 1 message class each sample is published as (:func:`message_from_sample`)."""


def message_from_sample(sample: object) -> Any:
    """The ROS 1 message of a :mod:`vinenav.types` sample (class: :data:`MESSAGE_CLASS_OF_SAMPLE`),
    its fields as a bag's (:class:`~vinenav.io.rosbag.builder.MessageBuilder`).

    Raises:
        InputError: not a vinenav sample, or a field of the wrong shape or dtype.
    """
    return _BUILDER.build(sample)


def static_tf_message(transforms: Sequence[StaticTransform], stamp_s: float) -> TFMessage:
    """``/tf_static``: every fixed transform ``T_parent_child``, stamped ``stamp_s``."""
    return _BUILDER.tf_message(transforms, stamp_s)


def clock_message(stamp_s: float) -> Clock:
    """``rosgraph_msgs/Clock`` at ``stamp_s`` (s)."""
    return Clock(clock=stamp_from_seconds(stamp_s))
