"""Per-type conversion between vinenav samples and ROS messages (``rosbags`` message objects).

Writing builds ROS 2 Humble messages (:func:`message_from_sample`); reading accepts the objects
``rosbags`` deserialises from a bag's own definitions, ROS 1 or ROS 2 (:func:`sample_from_message`),
with message types spelled the ROS 2 way (``sensor_msgs/msg/Imu``). Each message type has one
converter each way; stamps follow :mod:`vinenav.io.rosbag.time`.

| vinenav | ROS |
|---|---|
| ImuSample | sensor_msgs/msg/Imu |
| OdometrySample | nav_msgs/msg/Odometry |
| PoseSample | geometry_msgs/msg/PoseWithCovarianceStamped |
| TwistSample | geometry_msgs/msg/TwistWithCovarianceStamped |
| NavSatFixSample | sensor_msgs/msg/NavSatFix |
| JointStateSample | sensor_msgs/msg/JointState (effort is neither written nor read) |
| LaserScanSample | sensor_msgs/msg/LaserScan (float32 fields: values round to float32) |
| CameraInfoSample | sensor_msgs/msg/CameraInfo (monocular: R = I, P = [K 0]) |
| ImageSample | sensor_msgs/msg/Image (rgb8, bgr8, mono8, 16UC1, 32FC1) |
| list[StaticTransform] | tf2_msgs/msg/TFMessage |

GNSS fix quality, which ``NavSatFix`` lacks, travels in ``status`` when a sample states it (NMEA
GGA quality → status, :data:`vinenav.types.STATUS_OF_FIX_QUALITY`): 0 → -1, 1 → 0, 2 → 1, 4 and
5 → 2, 6 → 0; other qualities, and samples without one, keep the sample's ``status``. Reading
keeps the raw fields (``status``, ``service``, covariance and its type) and leaves
``fix_quality`` ``None``:
inferring a quality from them is a policy, :func:`vinenav.odometry.gnss.fix_quality_of`.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.typesys.store import Typestore

from vinenav.errors import InputError
from vinenav.io.rosbag.fields import SampleReader
from vinenav.io.rosbag.images import image_rows
from vinenav.io.rosbag.open import humble_typestore
from vinenav.io.rosbag.time import seconds_from_time, time_from_seconds
from vinenav.recording import normalise_frame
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

Sample = (
    ImuSample
    | OdometrySample
    | PoseSample
    | TwistSample
    | NavSatFixSample
    | JointStateSample
    | LaserScanSample
    | CameraInfoSample
    | ImageSample
)
SensorSample = ImuSample | OdometrySample | PoseSample | TwistSample
"""The samples the fusion stage consumes."""

IMU = "sensor_msgs/msg/Imu"
ODOMETRY = "nav_msgs/msg/Odometry"
POSE = "geometry_msgs/msg/PoseWithCovarianceStamped"
TWIST = "geometry_msgs/msg/TwistWithCovarianceStamped"
NAVSATFIX = "sensor_msgs/msg/NavSatFix"
JOINT_STATE = "sensor_msgs/msg/JointState"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
IMAGE = "sensor_msgs/msg/Image"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
"""Where tf2 publishes and records fixed transforms (``TF_MESSAGE``, latched)."""

MSGTYPE_OF_SAMPLE: dict[type[Sample], str] = {
    ImuSample: IMU,
    OdometrySample: ODOMETRY,
    PoseSample: POSE,
    TwistSample: TWIST,
    NavSatFixSample: NAVSATFIX,
    JointStateSample: JOINT_STATE,
    LaserScanSample: LASER_SCAN,
    CameraInfoSample: CAMERA_INFO,
    ImageSample: IMAGE,
}
"""The ROS message type each sample class is written as."""

SAMPLE_MSGTYPES: tuple[str, ...] = tuple(MSGTYPE_OF_SAMPLE.values())
"""Message types :func:`sample_from_message` converts."""

SENSOR_MSGTYPES: tuple[str, ...] = (IMU, ODOMETRY, POSE, TWIST)
"""Message types of :data:`SensorSample`."""

# --- writing --------------------------------------------------------------------------------------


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


class _Builder:
    """Constructors of ROS 2 Humble message objects from vinenav values."""

    def __init__(self, typestore: Typestore) -> None:
        self.t = typestore.types

    def header(self, stamp_s: float, frame_id: str) -> Any:
        sec, nanosec = time_from_seconds(stamp_s)
        time = self.t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
        return self.t["std_msgs/msg/Header"](stamp=time, frame_id=frame_id)

    def vector3(self, values: Any, field: str, kind: str = "Vector3") -> Any:
        x, y, z = _floats(values, (3,), field).tolist()
        return self.t[f"geometry_msgs/msg/{kind}"](x=x, y=y, z=z)

    def quaternion(self, values: Any, field: str) -> Any:
        x, y, z, w = _floats(values, (4,), field).tolist()
        return self.t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)

    def pose_cov(self, position: Any, quat: Any, cov: Any) -> Any:
        pose = self.t["geometry_msgs/msg/Pose"](
            position=self.vector3(position, "position_xyz", "Point"),
            orientation=self.quaternion(quat, "quat_xyzw"),
        )
        return self.t["geometry_msgs/msg/PoseWithCovariance"](
            pose=pose, covariance=_floats(cov, (6, 6), "pose_cov")
        )

    def twist_cov(self, linear: Any, angular: Any, cov: Any) -> Any:
        twist = self.t["geometry_msgs/msg/Twist"](
            linear=self.vector3(linear, "linear_velocity"),
            angular=self.vector3(angular, "angular_velocity"),
        )
        return self.t["geometry_msgs/msg/TwistWithCovariance"](
            twist=twist, covariance=_floats(cov, (6, 6), "twist_cov")
        )

    def imu(self, s: ImuSample) -> Any:
        return self.t[IMU](
            header=self.header(s.stamp_s, s.frame_id),
            orientation=self.quaternion(s.quat_xyzw, "quat_xyzw"),
            orientation_covariance=_floats(s.orientation_cov, (3, 3), "orientation_cov"),
            angular_velocity=self.vector3(s.angular_velocity, "angular_velocity"),
            angular_velocity_covariance=_floats(
                s.angular_velocity_cov, (3, 3), "angular_velocity_cov"
            ),
            linear_acceleration=self.vector3(s.linear_acceleration, "linear_acceleration"),
            linear_acceleration_covariance=_floats(
                s.linear_acceleration_cov, (3, 3), "linear_acceleration_cov"
            ),
        )

    def odometry(self, s: OdometrySample) -> Any:
        return self.t[ODOMETRY](
            header=self.header(s.stamp_s, s.frame_id),
            child_frame_id=s.child_frame_id,
            pose=self.pose_cov(s.position_xyz, s.quat_xyzw, s.pose_cov),
            twist=self.twist_cov(s.linear_velocity, s.angular_velocity, s.twist_cov),
        )

    def pose(self, s: PoseSample) -> Any:
        return self.t[POSE](
            header=self.header(s.stamp_s, s.frame_id),
            pose=self.pose_cov(s.position_xyz, s.quat_xyzw, s.pose_cov),
        )

    def twist(self, s: TwistSample) -> Any:
        return self.t[TWIST](
            header=self.header(s.stamp_s, s.frame_id),
            twist=self.twist_cov(s.linear_velocity, s.angular_velocity, s.twist_cov),
        )

    def navsatfix(self, s: NavSatFixSample) -> Any:
        status = self.t["sensor_msgs/msg/NavSatStatus"](
            status=status_of_fix(s), service=int(s.service)
        )
        return self.t[NAVSATFIX](
            header=self.header(s.stamp_s, s.frame_id),
            status=status,
            latitude=float(s.latitude_deg),
            longitude=float(s.longitude_deg),
            altitude=float(s.altitude_m),
            position_covariance=_floats(s.position_cov, (3, 3), "position_cov"),
            position_covariance_type=int(s.cov_type),
        )

    def joint_state(self, s: JointStateSample) -> Any:
        return self.t[JOINT_STATE](
            header=self.header(s.stamp_s, ""),
            name=[str(name) for name in s.names],
            position=_vector1d(s.positions_rad, "positions_rad"),
            velocity=_vector1d(s.velocities_rad_s, "velocities_rad_s"),
            effort=np.empty(0, dtype=np.float64),
        )

    def laser_scan(self, s: LaserScanSample) -> Any:
        ranges = _vector1d(s.ranges_m, "ranges_m", np.float32)
        last = max(ranges.size - 1, 0)
        return self.t[LASER_SCAN](
            header=self.header(s.stamp_s, s.frame_id),
            angle_min=float(s.angle_min_rad),
            angle_max=float(s.angle_min_rad) + last * float(s.angle_increment_rad),
            angle_increment=float(s.angle_increment_rad),
            time_increment=float(s.time_increment_s),
            scan_time=float(s.scan_time_s),
            range_min=float(s.range_min_m),
            range_max=float(s.range_max_m),
            ranges=ranges,
            intensities=_vector1d(s.intensities, "intensities", np.float32),
        )

    def camera_info(self, s: CameraInfoSample) -> Any:
        k = _floats(s.K, (3, 3), "K")
        p = np.zeros((3, 4))
        p[:, :3] = k.reshape(3, 3)
        roi = self.t["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        )
        return self.t[CAMERA_INFO](
            header=self.header(s.stamp_s, s.frame_id),
            height=int(s.height),
            width=int(s.width),
            distortion_model=s.distortion_model,
            d=_vector1d(s.D, "D"),
            k=k,
            r=np.eye(3).reshape(-1),
            p=p.reshape(-1),
            binning_x=0,
            binning_y=0,
            roi=roi,
        )

    def image(self, s: ImageSample) -> Any:
        height, width, step, data = image_rows(s)
        return self.t[IMAGE](
            header=self.header(s.stamp_s, s.frame_id),
            height=height,
            width=width,
            encoding=s.encoding,
            is_bigendian=int(sys.byteorder == "big"),
            step=step,
            data=data,
        )

    def tf_message(self, transforms: Sequence[StaticTransform], stamp_s: float) -> Any:
        stamped = [
            self.t["geometry_msgs/msg/TransformStamped"](
                header=self.header(stamp_s, tf.parent_frame),
                child_frame_id=tf.child_frame,
                transform=self.t["geometry_msgs/msg/Transform"](
                    translation=self.vector3(tf.translation_xyz, "translation_xyz"),
                    rotation=self.quaternion(tf.quat_xyzw, "quat_xyzw"),
                ),
            )
            for tf in transforms
        ]
        return self.t[TF_MESSAGE](transforms=stamped)


_BUILD: dict[type[Sample], Callable[[_Builder, Any], Any]] = {
    ImuSample: _Builder.imu,
    OdometrySample: _Builder.odometry,
    PoseSample: _Builder.pose,
    TwistSample: _Builder.twist,
    NavSatFixSample: _Builder.navsatfix,
    JointStateSample: _Builder.joint_state,
    LaserScanSample: _Builder.laser_scan,
    CameraInfoSample: _Builder.camera_info,
    ImageSample: _Builder.image,
}


@cache
def _builder() -> _Builder:
    return _Builder(humble_typestore())


def message_from_sample(sample: Sample) -> tuple[str, Any]:
    """The ROS 2 Humble message type and message object for ``sample``.

    Raises:
        InputError: not a vinenav sample, or a field of the wrong shape, dtype or value (the
            error's ``field`` names it).
    """
    build = _BUILD.get(type(sample))
    if build is None:
        raise InputError(f"cannot write a {type(sample).__name__} as a ROS message")
    return MSGTYPE_OF_SAMPLE[type(sample)], build(_builder(), sample)


def tf_message_from_static_transforms(transforms: Sequence[StaticTransform], stamp_s: float) -> Any:
    """A ``tf2_msgs/msg/TFMessage`` holding ``transforms``, every header stamped ``stamp_s``."""
    return _builder().tf_message(transforms, stamp_s)


# --- reading --------------------------------------------------------------------------------------


_BAG = SampleReader(
    stamp_s=lambda stamp: seconds_from_time(stamp.sec, stamp.nanosec), frame=normalise_frame
)
"""A bag's messages as ``rosbags`` deserialises them (ROS 1 stamps too: ``sec``/``nanosec``)."""

_READ: dict[str, Callable[[Any], Sample]] = {
    IMU: _BAG.imu,
    ODOMETRY: _BAG.odometry,
    POSE: _BAG.pose,
    TWIST: _BAG.twist,
    NAVSATFIX: _BAG.navsatfix,
    JOINT_STATE: _BAG.joint_state,
    LASER_SCAN: _BAG.laser_scan,
    CAMERA_INFO: _BAG.camera_info,
    IMAGE: _BAG.image,
}


def sample_from_message(msg: Any, msgtype: str) -> Sample:
    """The vinenav sample of a deserialised ROS 1 or ROS 2 message of type ``msgtype``.

    Raises:
        InputError: ``msgtype`` is not one of :data:`SAMPLE_MSGTYPES` (field ``msgtype``), or the
            message's content cannot be decoded (e.g. an image encoding).
    """
    convert = _READ.get(msgtype)
    if convert is None:
        raise InputError(
            f"unsupported message type {msgtype}; supported: {', '.join(SAMPLE_MSGTYPES)}",
            field="msgtype",
        )
    return convert(msg)


def static_transforms_from_message(msg: Any) -> list[StaticTransform]:
    """The transforms ``T_parent_child`` of a ``tf2_msgs/msg/TFMessage`` (ROS 1 ``tf/tfMessage``
    alike): translation in metres, rotation as a quaternion xyzw, frame ids normalised."""
    return _BAG.static_transforms(msg)
