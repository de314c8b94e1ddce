"""ROS 1 messages to and from :mod:`vinenav.types` (no ``rospy``: genpy message classes only).

Stamps are float seconds (``secs + nsecs·1e-9``, correctly rounded) in, integer nanoseconds out;
covariances are the messages' row-major 6x6 / 3x3 arrays as matrices. Frames are the messages'.
"""

from __future__ import annotations

from collections.abc import Sequence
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
from sensor_msgs.msg import Imu
from tf2_msgs.msg import TFMessage

from vinenav.fusion.localizer import FilteredState
from vinenav.fusion.prepare import Sample
from vinenav.recording import normalise_frame
from vinenav.stream.core import SensorDiagnostics, StampedTransform
from vinenav.types import ImuSample, OdometrySample, PoseSample, StaticTransform, TwistSample

MESSAGE_CLASSES: dict[str, Any] = {
    "odom": Odometry,
    "imu": Imu,
    "pose": PoseWithCovarianceStamped,
    "twist": TwistWithCovarianceStamped,
}
"""The ROS 1 message class each sensor kind subscribes to."""
_NS_PER_S = 1_000_000_000


def seconds_from_stamp(stamp: Any) -> float:
    """Float seconds of a ``genpy.Time`` (the float64 nearest to ``secs + nsecs·1e-9``)."""
    return (int(stamp.secs) * _NS_PER_S + int(stamp.nsecs)) / _NS_PER_S


def stamp_from_seconds(stamp_s: float) -> Time:
    """A ``genpy.Time`` of float seconds (rounded to the nanosecond)."""
    ns = round(stamp_s * _NS_PER_S)
    return Time(ns // _NS_PER_S, ns % _NS_PER_S)


def _vec(v: Any) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=np.float64)


def _quat(q: Any) -> np.ndarray:
    return np.array([q.x, q.y, q.z, q.w], dtype=np.float64)


def _mat(values: Sequence[float], n: int) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).reshape(n, n).copy()


def sample_from_message(kind: str, msg: Any) -> Sample:
    """The vinenav sample of one message of sensor kind ``kind`` (see :data:`MESSAGE_CLASSES`)."""
    stamp = seconds_from_stamp(msg.header.stamp)
    frame = normalise_frame(msg.header.frame_id)
    if kind == "imu":
        return ImuSample(
            stamp,
            frame,
            _quat(msg.orientation),
            _mat(msg.orientation_covariance, 3),
            _vec(msg.angular_velocity),
            _mat(msg.angular_velocity_covariance, 3),
            _vec(msg.linear_acceleration),
            _mat(msg.linear_acceleration_covariance, 3),
        )
    if kind == "odom":
        return OdometrySample(
            stamp,
            frame,
            normalise_frame(msg.child_frame_id),
            _vec(msg.pose.pose.position),
            _quat(msg.pose.pose.orientation),
            _mat(msg.pose.covariance, 6),
            _vec(msg.twist.twist.linear),
            _vec(msg.twist.twist.angular),
            _mat(msg.twist.covariance, 6),
        )
    if kind == "pose":
        return pose_from_message(msg)
    return TwistSample(
        stamp,
        frame,
        _vec(msg.twist.twist.linear),
        _vec(msg.twist.twist.angular),
        _mat(msg.twist.covariance, 6),
    )


def pose_from_message(msg: PoseWithCovarianceStamped) -> PoseSample:
    """A ``geometry_msgs/PoseWithCovarianceStamped`` (a sensor's, or ``set_pose``)."""
    return PoseSample(
        seconds_from_stamp(msg.header.stamp),
        normalise_frame(msg.header.frame_id),
        _vec(msg.pose.pose.position),
        _quat(msg.pose.pose.orientation),
        _mat(msg.pose.covariance, 6),
    )


def transforms_from_message(msg: TFMessage) -> list[StampedTransform]:
    """Every transform of a ``tf2_msgs/TFMessage`` (``/tf`` or ``/tf_static``)."""
    return [
        StampedTransform(
            seconds_from_stamp(tf.header.stamp),
            normalise_frame(tf.header.frame_id),
            normalise_frame(tf.child_frame_id),
            _vec(tf.transform.translation),
            _quat(tf.transform.rotation),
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
    filters: Sequence[tuple[str, Sequence[SensorDiagnostics], int]],
) -> DiagnosticArray:
    """``diagnostic_msgs/DiagnosticArray``: per filter (label, its sensors, states published) one
    status for the filter and one per sensor (its counts as key-values)."""
    msg = DiagnosticArray()
    msg.header.stamp = stamp_from_seconds(stamp_s)
    prefix = len(filters) > 1
    for label, sensors, published in filters:
        name = f"{node_name}: {label}: " if prefix else f"{node_name}: "
        msg.status.append(
            DiagnosticStatus(
                level=DiagnosticStatus.OK,
                name=name + "filter",
                message="publishing" if published else "waiting for a first measurement",
                hardware_id="none",
                values=[KeyValue("published_states", str(published))],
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
