"""ROS message fields -> vinenav samples, for every transport: one mapping per message type.

The objects ``rosbags`` deserialises from a bag (ROS 1 or ROS 2 definitions) and the ``genpy``
messages a live ROS 1 node receives spell their fields alike, but for two things the transport
supplies to :class:`SampleReader`: how a ``header.stamp`` becomes seconds (``sec``/``nanosec`` in
``rosbags``, ``secs``/``nsecs`` in ``genpy``) and what happens to a frame id (a bag's is normalised
here; the live node's stays as received, so that its stream core can count a leading '/').
ROS 1 spells ``CameraInfo``'s matrices in capitals (``K``, ``D``), ROS 2 in lower case; both read.
Covariances are the messages' row-major 3x3 / 6x6 arrays as matrices; positions in metres,
quaternions xyzw, rates rad/s, as :mod:`vinenav.types` documents.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vinenav.io.rosbag.images import pixels_from_image
from vinenav.types import (
    CameraInfoSample,
    ImageSample,
    ImuSample,
    JointStateSample,
    LaserScanSample,
    NavSatFixSample,
    OdometrySample,
    PoseSample,
    StaticTransform,
    TwistSample,
)


def vector(v: Any) -> NDArray[np.float64]:
    """A ``Vector3`` / ``Point`` as a (3,) array."""
    return np.array([v.x, v.y, v.z], dtype=np.float64)


def quaternion(q: Any) -> NDArray[np.float64]:
    """A ``Quaternion`` as a (4,) array, xyzw."""
    return np.array([q.x, q.y, q.z, q.w], dtype=np.float64)


def _matrix(values: Any, n: int) -> NDArray[np.float64]:
    return np.array(values, dtype=np.float64).reshape(n, n)


def _array(values: Any) -> NDArray[np.float64]:
    return np.array(values, dtype=np.float64)


@dataclass(frozen=True)
class SampleReader:
    """Reads one message of each supported type into its sample.

    Attributes:
        stamp_s: a message's ``header.stamp`` -> float seconds.
        frame: a received frame id -> the frame id the sample carries.
    """

    stamp_s: Callable[[Any], float]
    frame: Callable[[str], str]

    def imu(self, msg: Any) -> ImuSample:
        """``sensor_msgs/Imu``."""
        return ImuSample(
            self.stamp_s(msg.header.stamp),
            self.frame(msg.header.frame_id),
            quaternion(msg.orientation),
            _matrix(msg.orientation_covariance, 3),
            vector(msg.angular_velocity),
            _matrix(msg.angular_velocity_covariance, 3),
            vector(msg.linear_acceleration),
            _matrix(msg.linear_acceleration_covariance, 3),
        )

    def odometry(self, msg: Any) -> OdometrySample:
        """``nav_msgs/Odometry``."""
        pose, twist = msg.pose, msg.twist
        return OdometrySample(
            self.stamp_s(msg.header.stamp),
            self.frame(msg.header.frame_id),
            self.frame(msg.child_frame_id),
            vector(pose.pose.position),
            quaternion(pose.pose.orientation),
            _matrix(pose.covariance, 6),
            vector(twist.twist.linear),
            vector(twist.twist.angular),
            _matrix(twist.covariance, 6),
        )

    def pose(self, msg: Any) -> PoseSample:
        """``geometry_msgs/PoseWithCovarianceStamped``."""
        return PoseSample(
            self.stamp_s(msg.header.stamp),
            self.frame(msg.header.frame_id),
            vector(msg.pose.pose.position),
            quaternion(msg.pose.pose.orientation),
            _matrix(msg.pose.covariance, 6),
        )

    def twist(self, msg: Any) -> TwistSample:
        """``geometry_msgs/TwistWithCovarianceStamped``."""
        return TwistSample(
            self.stamp_s(msg.header.stamp),
            self.frame(msg.header.frame_id),
            vector(msg.twist.twist.linear),
            vector(msg.twist.twist.angular),
            _matrix(msg.twist.covariance, 6),
        )

    def navsatfix(self, msg: Any) -> NavSatFixSample:
        """``sensor_msgs/NavSatFix``: the raw fields (``fix_quality`` is left ``None``: inferring
        it is the GNSS stage's policy, :func:`vinenav.odometry.gnss.fix_quality_of`)."""
        return NavSatFixSample(
            self.stamp_s(msg.header.stamp),
            self.frame(msg.header.frame_id),
            float(msg.latitude),
            float(msg.longitude),
            float(msg.altitude),
            int(msg.status.status),
            _matrix(msg.position_covariance, 3),
            int(msg.position_covariance_type),
            None,
            int(msg.status.service),
        )

    def joint_state(self, msg: Any) -> JointStateSample:
        """``sensor_msgs/JointState`` (angles rad, rates rad/s; effort is not read)."""
        return JointStateSample(
            self.stamp_s(msg.header.stamp),
            tuple(str(name) for name in msg.name),
            _array(msg.position),
            _array(msg.velocity),
        )

    def laser_scan(self, msg: Any) -> LaserScanSample:
        """``sensor_msgs/LaserScan``."""
        return LaserScanSample(
            self.stamp_s(msg.header.stamp),
            self.frame(msg.header.frame_id),
            float(msg.angle_min),
            float(msg.angle_increment),
            float(msg.range_min),
            float(msg.range_max),
            _array(msg.ranges),
            _array(msg.intensities),
            float(msg.time_increment),
            float(msg.scan_time),
        )

    def camera_info(self, msg: Any) -> CameraInfoSample:
        """``sensor_msgs/CameraInfo`` (size, K as a matrix, D, the distortion model)."""
        ros1 = hasattr(msg, "K")
        return CameraInfoSample(
            self.stamp_s(msg.header.stamp),
            self.frame(msg.header.frame_id),
            int(msg.width),
            int(msg.height),
            _matrix(msg.K if ros1 else msg.k, 3),
            _array(msg.D if ros1 else msg.d),
            msg.distortion_model,
        )

    def image(self, msg: Any) -> ImageSample:
        """``sensor_msgs/Image``: its pixels as a new native-order array.

        Raises:
            InputError: an unsupported encoding, or ``step``/``data`` too short for the size.
        """
        return ImageSample(
            self.stamp_s(msg.header.stamp),
            self.frame(msg.header.frame_id),
            msg.encoding,
            pixels_from_image(msg),
        )

    def static_transforms(self, msg: Any) -> list[StaticTransform]:
        """The transforms ``T_parent_child`` of a ``tf2_msgs/TFMessage`` (translation metres,
        rotation xyzw), without their stamps."""
        return [
            StaticTransform(
                self.frame(tf.header.frame_id),
                self.frame(tf.child_frame_id),
                vector(tf.transform.translation),
                quaternion(tf.transform.rotation),
            )
            for tf in msg.transforms
        ]
