"""vinenav samples -> ROS messages, for every transport: one mapping per message type.

A transport supplies a :class:`MessageKit`: how to make a message of a type, a stamp, an array
field and an image's bytes, and how ``CameraInfo`` spells its matrices (``K`` in ROS 1, ``k`` in
ROS 2). :class:`MessageBuilder` fills the fields the same way for all: a monocular ``CameraInfo``
with R = I and P = [K 0]; a fix's GGA quality, when the sample states one, as its ``status``
(:func:`vinenav.types.status_of_fix`); images in the machine's byte order without row padding;
LaserScan ranges as float32. Stamps become integer nanoseconds by the one rule of
:mod:`vinenav.io.rosbag.time`.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from vinenav.errors import InputError
from vinenav.io.rosbag.images import image_rows
from vinenav.io.rosbag.msgtypes import (
    CAMERA_INFO,
    IMAGE,
    IMU,
    JOINT_STATE,
    LASER_SCAN,
    NAVSATFIX,
    ODOMETRY,
    POSE,
    TF_MESSAGE,
    TWIST,
)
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
    status_of_fix,
)


class MessageKit(Protocol):
    """What a transport supplies to :class:`MessageBuilder`.

    Attributes:
        camera_matrices: the names of ``CameraInfo``'s D, K, R and P fields.
    """

    camera_matrices: tuple[str, str, str, str]

    def new(self, msgtype: str, **fields: Any) -> Any:
        """A message of ``msgtype`` (ROS 2 spelling) with ``fields``."""

    def time(self, stamp_s: float) -> Any:
        """The transport's time of ``stamp_s`` seconds."""

    def array(self, values: NDArray[Any]) -> Any:
        """A numeric array field (1-D) as the transport holds it."""

    def data(self, data: NDArray[np.uint8]) -> Any:
        """An image's bytes as the transport holds them."""


def _floats(values: Any, shape: tuple[int, ...], field: str) -> NDArray[np.float64]:
    """``values`` as float64 of ``shape`` (flattened), or InputError naming ``field``."""
    array = np.asarray(values, dtype=np.float64)
    if array.shape != shape:
        raise InputError(f"expected shape {shape}, got {array.shape}", field=field)
    return array.reshape(-1)


def _vector1d(values: Any, field: str, dtype: type[np.generic] = np.float64) -> NDArray[Any]:
    array = np.asarray(values, dtype=dtype)
    if array.ndim != 1:
        raise InputError(f"expected a 1-D array, got shape {array.shape}", field=field)
    return array


class MessageBuilder:
    """Builds the message of each supported sample with a transport's :class:`MessageKit`
    (message types spelled the ROS 2 way, ``sensor_msgs/msg/Imu``).

    Every method raises :class:`~vinenav.errors.InputError` naming the field whose shape or
    dtype does not fit the message.
    """

    def __init__(self, kit: MessageKit) -> None:
        self.kit = kit

    def build(self, sample: object) -> Any:
        """The message of ``sample`` (of type :data:`.msgtypes.MSGTYPE_OF_SAMPLE` names).

        Raises:
            InputError: not a vinenav sample, or a field of the wrong shape or dtype.
        """
        build = _BUILD.get(type(sample))
        if build is None:
            raise InputError(f"cannot write a {type(sample).__name__} as a ROS message")
        return build(self, sample)

    def _new(self, msgtype: str, **fields: Any) -> Any:
        return self.kit.new(msgtype, **fields)

    def _floats(self, values: Any, shape: tuple[int, ...], field: str) -> Any:
        return self.kit.array(_floats(values, shape, field))

    def _vector1d(self, values: Any, field: str, dtype: type[np.generic] = np.float64) -> Any:
        return self.kit.array(_vector1d(values, field, dtype))

    def header(self, stamp_s: float, frame_id: str) -> Any:
        """``std_msgs/Header`` at ``stamp_s`` seconds."""
        return self._new("std_msgs/msg/Header", stamp=self.kit.time(stamp_s), frame_id=frame_id)

    def vector3(self, values: Any, field: str, kind: str = "Vector3") -> Any:
        """``geometry_msgs/Vector3`` (or ``kind`` ``Point``) of 3 values."""
        x, y, z = _floats(values, (3,), field).tolist()
        return self._new(f"geometry_msgs/msg/{kind}", x=x, y=y, z=z)

    def quaternion(self, values: Any, field: str) -> Any:
        """``geometry_msgs/Quaternion`` of 4 values, xyzw."""
        x, y, z, w = _floats(values, (4,), field).tolist()
        return self._new("geometry_msgs/msg/Quaternion", x=x, y=y, z=z, w=w)

    def pose_cov(self, position: Any, quat: Any, cov: Any) -> Any:
        """``geometry_msgs/PoseWithCovariance``."""
        pose = self._new(
            "geometry_msgs/msg/Pose",
            position=self.vector3(position, "position_xyz", "Point"),
            orientation=self.quaternion(quat, "quat_xyzw"),
        )
        return self._new(
            "geometry_msgs/msg/PoseWithCovariance",
            pose=pose,
            covariance=self._floats(cov, (6, 6), "pose_cov"),
        )

    def twist_cov(self, linear: Any, angular: Any, cov: Any) -> Any:
        """``geometry_msgs/TwistWithCovariance``."""
        twist = self._new(
            "geometry_msgs/msg/Twist",
            linear=self.vector3(linear, "linear_velocity"),
            angular=self.vector3(angular, "angular_velocity"),
        )
        return self._new(
            "geometry_msgs/msg/TwistWithCovariance",
            twist=twist,
            covariance=self._floats(cov, (6, 6), "twist_cov"),
        )

    def imu(self, s: ImuSample) -> Any:
        """``sensor_msgs/Imu``."""
        return self._new(
            IMU,
            header=self.header(s.stamp_s, s.frame_id),
            orientation=self.quaternion(s.quat_xyzw, "quat_xyzw"),
            orientation_covariance=self._floats(s.orientation_cov, (3, 3), "orientation_cov"),
            angular_velocity=self.vector3(s.angular_velocity, "angular_velocity"),
            angular_velocity_covariance=self._floats(
                s.angular_velocity_cov, (3, 3), "angular_velocity_cov"
            ),
            linear_acceleration=self.vector3(s.linear_acceleration, "linear_acceleration"),
            linear_acceleration_covariance=self._floats(
                s.linear_acceleration_cov, (3, 3), "linear_acceleration_cov"
            ),
        )

    def odometry(self, s: OdometrySample) -> Any:
        """``nav_msgs/Odometry``."""
        return self._new(
            ODOMETRY,
            header=self.header(s.stamp_s, s.frame_id),
            child_frame_id=s.child_frame_id,
            pose=self.pose_cov(s.position_xyz, s.quat_xyzw, s.pose_cov),
            twist=self.twist_cov(s.linear_velocity, s.angular_velocity, s.twist_cov),
        )

    def pose(self, s: PoseSample) -> Any:
        """``geometry_msgs/PoseWithCovarianceStamped``."""
        return self._new(
            POSE,
            header=self.header(s.stamp_s, s.frame_id),
            pose=self.pose_cov(s.position_xyz, s.quat_xyzw, s.pose_cov),
        )

    def twist(self, s: TwistSample) -> Any:
        """``geometry_msgs/TwistWithCovarianceStamped``."""
        return self._new(
            TWIST,
            header=self.header(s.stamp_s, s.frame_id),
            twist=self.twist_cov(s.linear_velocity, s.angular_velocity, s.twist_cov),
        )

    def navsatfix(self, s: NavSatFixSample) -> Any:
        """``sensor_msgs/NavSatFix`` (a stated GGA quality travels in ``status``)."""
        status = self._new(
            "sensor_msgs/msg/NavSatStatus", status=status_of_fix(s), service=int(s.service)
        )
        return self._new(
            NAVSATFIX,
            header=self.header(s.stamp_s, s.frame_id),
            status=status,
            latitude=float(s.latitude_deg),
            longitude=float(s.longitude_deg),
            altitude=float(s.altitude_m),
            position_covariance=self._floats(s.position_cov, (3, 3), "position_cov"),
            position_covariance_type=int(s.cov_type),
        )

    def joint_state(self, s: JointStateSample) -> Any:
        """``sensor_msgs/JointState`` (no frame; effort empty)."""
        return self._new(
            JOINT_STATE,
            header=self.header(s.stamp_s, ""),
            name=[str(name) for name in s.names],
            position=self._vector1d(s.positions_rad, "positions_rad"),
            velocity=self._vector1d(s.velocities_rad_s, "velocities_rad_s"),
            effort=self.kit.array(np.empty(0, dtype=np.float64)),
        )

    def laser_scan(self, s: LaserScanSample) -> Any:
        """``sensor_msgs/LaserScan`` (float32 ranges and intensities)."""
        ranges = _vector1d(s.ranges_m, "ranges_m", np.float32)
        last = max(ranges.size - 1, 0)
        return self._new(
            LASER_SCAN,
            header=self.header(s.stamp_s, s.frame_id),
            angle_min=float(s.angle_min_rad),
            angle_max=float(s.angle_min_rad) + last * float(s.angle_increment_rad),
            angle_increment=float(s.angle_increment_rad),
            time_increment=float(s.time_increment_s),
            scan_time=float(s.scan_time_s),
            range_min=float(s.range_min_m),
            range_max=float(s.range_max_m),
            ranges=self.kit.array(ranges),
            intensities=self._vector1d(s.intensities, "intensities", np.float32),
        )

    def camera_info(self, s: CameraInfoSample) -> Any:
        """``sensor_msgs/CameraInfo``, monocular: R = I, P = [K 0]."""
        k = _floats(s.K, (3, 3), "K")
        p = np.zeros((3, 4))
        p[:, :3] = k.reshape(3, 3)
        d_name, k_name, r_name, p_name = self.kit.camera_matrices
        roi = self._new(
            "sensor_msgs/msg/RegionOfInterest",
            x_offset=0,
            y_offset=0,
            height=0,
            width=0,
            do_rectify=False,
        )
        return self._new(
            CAMERA_INFO,
            header=self.header(s.stamp_s, s.frame_id),
            height=int(s.height),
            width=int(s.width),
            distortion_model=s.distortion_model,
            **{
                d_name: self._vector1d(s.D, "D"),
                k_name: self.kit.array(k),
                r_name: self.kit.array(np.eye(3).reshape(-1)),
                p_name: self.kit.array(p.reshape(-1)),
            },
            binning_x=0,
            binning_y=0,
            roi=roi,
        )

    def image(self, s: ImageSample) -> Any:
        """``sensor_msgs/Image`` in the machine's byte order, rows unpadded."""
        height, width, step, data = image_rows(s)
        return self._new(
            IMAGE,
            header=self.header(s.stamp_s, s.frame_id),
            height=height,
            width=width,
            encoding=s.encoding,
            is_bigendian=int(sys.byteorder == "big"),
            step=step,
            data=self.kit.data(data),
        )

    def tf_message(self, transforms: Sequence[StaticTransform], stamp_s: float) -> Any:
        """``tf2_msgs/TFMessage`` of ``transforms``, every header stamped ``stamp_s``."""
        stamped = [
            self._new(
                "geometry_msgs/msg/TransformStamped",
                header=self.header(stamp_s, tf.parent_frame),
                child_frame_id=tf.child_frame,
                transform=self._new(
                    "geometry_msgs/msg/Transform",
                    translation=self.vector3(tf.translation_xyz, "translation_xyz"),
                    rotation=self.quaternion(tf.quat_xyzw, "quat_xyzw"),
                ),
            )
            for tf in transforms
        ]
        return self._new(TF_MESSAGE, transforms=stamped)


_BUILD: dict[type, Callable[[MessageBuilder, Any], Any]] = {
    ImuSample: MessageBuilder.imu,
    OdometrySample: MessageBuilder.odometry,
    PoseSample: MessageBuilder.pose,
    TwistSample: MessageBuilder.twist,
    NavSatFixSample: MessageBuilder.navsatfix,
    JointStateSample: MessageBuilder.joint_state,
    LaserScanSample: MessageBuilder.laser_scan,
    CameraInfoSample: MessageBuilder.camera_info,
    ImageSample: MessageBuilder.image,
}
