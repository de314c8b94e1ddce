"""Per-type conversion between vinenav samples and ROS messages (``rosbags`` message objects).

Writing builds ROS 2 Humble messages (:func:`message_from_sample`); reading accepts the objects
``rosbags`` deserialises from a bag's own definitions, ROS 1 or ROS 2 (:func:`sample_from_message`),
with message types spelled the ROS 2 way (``sensor_msgs/msg/Imu``).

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

Stamps: float64 seconds become ``builtin_interfaces/Time`` exactly, i.e. the binary value of the
float is rounded to the nearest nanosecond, halves away from zero; ``(sec, nanosec)`` become the
float64 nearest to ``sec + nanosec·1e-9``. So a ``Time`` survives Time → float → Time below 2²² s
(48 days); epoch stamps (~1.7e9 s) are resolved to 2.4e-7 s by float64 itself. A float survives
float → Time → float when it is the float nearest its own nanosecond: always from 2²³ s on (every
epoch stamp), and below that for stamps made as ``ns / 1e9``, but not for sums such as
``1.0 + 0.02 * 7`` (1.1400000000000001 reads back as 1.14).

GNSS fix quality, which ``NavSatFix`` lacks, travels in ``status`` (NMEA GGA quality → status):
0 → -1, 1 → 0, 2 → 1, 4 and 5 → 2, 6 → 0 (other qualities keep the sample's ``status``). Reading
infers it back: -1 → 0, 0 → 1, 1 → 2, 2 → 4 (RTK fixed) when the covariance is known
(``cov_type`` > 0) and the largest horizontal standard deviation (square root of the largest
eigenvalue of the east/north block) is below :data:`RTK_FIXED_MAX_STD_M`, else 5 (RTK float).
Dead reckoning (6) therefore reads back as 1 and DGPS-less single fixes stay 1.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from vinenav.errors import InputError
from vinenav.io import ros_messages
from vinenav.io.ros_messages import IMU, ODOMETRY, POSE, TF, TWIST, seconds_from_time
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

NAVSATFIX = "sensor_msgs/msg/NavSatFix"
JOINT_STATE = "sensor_msgs/msg/JointState"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
IMAGE = "sensor_msgs/msg/Image"
TF_MESSAGE = TF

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

IMAGE_ENCODINGS: dict[str, tuple[type[np.generic], int]] = {
    "rgb8": (np.uint8, 3),
    "bgr8": (np.uint8, 3),
    "mono8": (np.uint8, 1),
    "16UC1": (np.uint16, 1),
    "32FC1": (np.float32, 1),
}
"""Image encoding -> (pixel dtype, channels)."""

STATUS_OF_FIX_QUALITY: dict[int, int] = {0: -1, 1: 0, 2: 1, 4: 2, 5: 2, 6: 0}
"""NMEA GGA fix quality -> NavSatStatus ``status`` when writing."""

RTK_FIXED_MAX_STD_M = 0.05
"""A GBAS fix reads as RTK fixed (4) below this horizontal standard deviation, else float (5)."""

_NS_PER_S = 1_000_000_000
_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1
_SERVICE_GPS = 1


@cache
def humble_typestore() -> Typestore:
    """ROS 2 Humble types: those messages are written with, and for bags without definitions."""
    return get_typestore(Stores.ROS2_HUMBLE)


# --- stamps -------------------------------------------------------------------------------------


def nanoseconds_from_seconds(stamp_s: float) -> int:
    """The exact value of ``stamp_s`` (seconds) in integer nanoseconds, halves away from zero.

    Raises:
        InputError: the stamp is NaN or infinite (field ``stamp_s``).
    """
    if not math.isfinite(stamp_s):
        raise InputError(f"stamp {stamp_s!r} is not finite", field="stamp_s")
    numerator, denominator = stamp_s.as_integer_ratio()  # exact; denominator a power of 2
    whole, remainder = divmod(abs(numerator) * _NS_PER_S, denominator)
    if 2 * remainder >= denominator:
        whole += 1
    return whole if numerator >= 0 else -whole


def time_from_seconds(stamp_s: float) -> tuple[int, int]:
    """``(sec, nanosec)`` of a ``builtin_interfaces/Time`` for ``stamp_s`` seconds.

    ``nanosec`` is in [0, 1e9); ``sec`` may be negative but must fit ROS 2's int32.

    Raises:
        InputError: non-finite stamp or one outside the int32 seconds of ROS 2 time.
    """
    sec, nanosec = divmod(nanoseconds_from_seconds(stamp_s), _NS_PER_S)
    if not _INT32_MIN <= sec <= _INT32_MAX:
        raise InputError(f"stamp {stamp_s!r} s is outside ROS 2 time (int32 s)", field="stamp_s")
    return sec, nanosec


def _stamp_s(header: Any) -> float:
    return seconds_from_time(header.stamp.sec, header.stamp.nanosec)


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


def _pixel_format(encoding: str) -> tuple[np.dtype[Any], int]:
    """Native pixel dtype and channel count of an image ``encoding``, or InputError."""
    if encoding not in IMAGE_ENCODINGS:
        raise InputError(
            f"unsupported image encoding {encoding!r}; supported: {', '.join(IMAGE_ENCODINGS)}",
            field="encoding",
        )
    base, channels = IMAGE_ENCODINGS[encoding]
    return np.dtype(base), channels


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
            status=STATUS_OF_FIX_QUALITY.get(int(s.fix_quality), int(s.status)),
            service=_SERVICE_GPS,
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
        dtype, channels = _pixel_format(s.encoding)
        pixels = np.asarray(s.data)
        ndim = 3 if channels > 1 else 2
        native = pixels.dtype.newbyteorder("=")
        if native != dtype or pixels.ndim != ndim or (ndim == 3 and pixels.shape[2] != 3):
            expected = "(H, W, 3)" if channels > 1 else "(H, W)"
            raise InputError(
                f"{s.encoding} needs {expected} {dtype.name}, got {pixels.shape} {pixels.dtype}",
                field="data",
            )
        height, width = pixels.shape[:2]
        return self.t[IMAGE](
            header=self.header(s.stamp_s, s.frame_id),
            height=height,
            width=width,
            encoding=s.encoding,
            is_bigendian=int(sys.byteorder == "big"),
            step=width * channels * dtype.itemsize,
            data=np.ascontiguousarray(pixels, dtype=dtype).reshape(-1).view(np.uint8),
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


def _matrix(values: Any, n: int) -> NDArray[np.float64]:
    return np.array(values, dtype=np.float64).reshape(n, n)


def _array(values: Any) -> NDArray[np.float64]:
    return np.array(values, dtype=np.float64)


def fix_quality_from_navsat(status: int, position_cov: NDArray[np.float64], cov_type: int) -> int:
    """NMEA GGA quality implied by a NavSatFix ``status`` and ENU ``position_cov`` (3, 3), m²."""
    if status != 2:
        return {-1: 0, 0: 1, 1: 2}.get(status, 0)
    horizontal = position_cov[:2, :2]
    if cov_type <= 0 or not np.all(np.isfinite(horizontal)):
        return 5
    largest_std_m = math.sqrt(max(float(np.linalg.eigvalsh(horizontal)[-1]), 0.0))
    return 4 if largest_std_m < RTK_FIXED_MAX_STD_M else 5


def _navsatfix(msg: Any, _: str) -> NavSatFixSample:
    status = int(msg.status.status)
    cov = _matrix(msg.position_covariance, 3)
    cov_type = int(msg.position_covariance_type)
    return NavSatFixSample(
        _stamp_s(msg.header),
        msg.header.frame_id,
        float(msg.latitude),
        float(msg.longitude),
        float(msg.altitude),
        status,
        cov,
        cov_type,
        fix_quality_from_navsat(status, cov, cov_type),
    )


def _joint_state(msg: Any, _: str) -> JointStateSample:
    return JointStateSample(
        _stamp_s(msg.header), tuple(msg.name), _array(msg.position), _array(msg.velocity)
    )


def _laser_scan(msg: Any, _: str) -> LaserScanSample:
    return LaserScanSample(
        _stamp_s(msg.header),
        msg.header.frame_id,
        float(msg.angle_min),
        float(msg.angle_increment),
        float(msg.range_min),
        float(msg.range_max),
        _array(msg.ranges),
        _array(msg.intensities),
        float(msg.time_increment),
        float(msg.scan_time),
    )


def _camera_info(msg: Any, _: str) -> CameraInfoSample:
    ros1 = hasattr(msg, "K")  # ROS 1 spells the matrices in capitals
    return CameraInfoSample(
        _stamp_s(msg.header),
        msg.header.frame_id,
        int(msg.width),
        int(msg.height),
        _matrix(msg.K if ros1 else msg.k, 3),
        _array(msg.D if ros1 else msg.d),
        msg.distortion_model,
    )


def pixels_from_image(msg: Any) -> NDArray[np.generic]:
    """The pixels of a ``sensor_msgs/Image`` as a new native-order array (one copy of the data).

    Rows are read ``step`` bytes apart (padding skipped), in the byte order ``is_bigendian`` says.

    Raises:
        InputError: unsupported encoding (field ``encoding``), or ``step``/``data`` too short for
            ``height`` × ``width`` (field ``data``).
    """
    encoding = msg.encoding
    base, channels = _pixel_format(encoding)
    dtype = base.newbyteorder(">" if msg.is_bigendian else "<")
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    row_bytes = width * channels * dtype.itemsize
    data = np.asarray(msg.data, dtype=np.uint8)
    needed = step * (height - 1) + row_bytes if height else 0
    if step < row_bytes or data.size < needed:
        raise InputError(
            f"{encoding} image {width}x{height} needs step >= {row_bytes} and {needed} bytes, "
            f"got step {step} and {data.size} bytes",
            field="data",
        )
    shape: tuple[int, ...] = (height, width, channels) if channels > 1 else (height, width)
    strides = (step, channels * dtype.itemsize, dtype.itemsize)[: len(shape)]
    view = np.ndarray(shape, dtype=dtype, buffer=data, strides=strides)
    return view.astype(dtype.newbyteorder("="), order="C", copy=True)


def _image(msg: Any, _: str) -> ImageSample:
    return ImageSample(
        _stamp_s(msg.header), msg.header.frame_id, msg.encoding, pixels_from_image(msg)
    )


_READ: dict[str, Callable[[Any, str], Sample]] = {
    IMU: ros_messages.sample_from_message,
    ODOMETRY: ros_messages.sample_from_message,
    POSE: ros_messages.sample_from_message,
    TWIST: ros_messages.sample_from_message,
    NAVSATFIX: _navsatfix,
    JOINT_STATE: _joint_state,
    LASER_SCAN: _laser_scan,
    CAMERA_INFO: _camera_info,
    IMAGE: _image,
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
    return convert(msg, msgtype)


def static_transforms_from_message(msg: Any) -> list[StaticTransform]:
    """The transforms of a ``tf2_msgs/msg/TFMessage`` (ROS 1 ``tf/tfMessage`` alike)."""
    out: list[StaticTransform] = []
    for tf in msg.transforms:
        t, q = tf.transform.translation, tf.transform.rotation
        out.append(
            StaticTransform(
                tf.header.frame_id,
                tf.child_frame_id,
                np.array([t.x, t.y, t.z], dtype=np.float64),
                np.array([q.x, q.y, q.z, q.w], dtype=np.float64),
            )
        )
    return out
