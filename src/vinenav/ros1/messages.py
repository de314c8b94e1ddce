"""ROS 1 messages to and from :mod:`vinenav.types` (no ``rospy``: genpy message classes only).

Stamps are float seconds (``secs + nsecs·1e-9``, correctly rounded) in, integer nanoseconds out;
covariances are the messages' row-major 6x6 / 3x3 arrays as matrices. Frames are the messages'.
Every sample the simulator records becomes the ROS 1 message of the same ROS 2 type the bag holds
(:func:`message_from_sample`, the fields as :mod:`vinenav.io.rosbag.convert` writes them: a
monocular ``CameraInfo`` with R = I and P = [K 0], a fix's GGA quality as its ``status``, images
in the machine's byte order without row padding).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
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
    LaserScan,
    NavSatFix,
    NavSatStatus,
    RegionOfInterest,
)
from tf2_msgs.msg import TFMessage

from vinenav.fusion.localizer import FilteredState
from vinenav.fusion.prepare import Sample
from vinenav.io.rosbag.images import pixels_from_image
from vinenav.stream.core import SensorDiagnostics, StampedTransform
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
MESSAGE_CLASS_OF_SAMPLE: dict[type, Any] = {
    ImuSample: Imu,
    OdometrySample: Odometry,
    PoseSample: PoseWithCovarianceStamped,
    TwistSample: TwistWithCovarianceStamped,
    NavSatFixSample: NavSatFix,
    JointStateSample: JointState,
    LaserScanSample: LaserScan,
    CameraInfoSample: CameraInfo,
    ImageSample: Image,
}
"""The ROS 1 message class each sample is published as (:func:`message_from_sample`)."""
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


def sample_from_message(
    kind: str, msg: Any
) -> Sample | JointStateSample | NavSatFixSample | ImageSample | CameraInfoSample:
    """The vinenav sample of one message of sensor kind ``kind`` (see :data:`MESSAGE_CLASSES`).

    Raises:
        InputError: an image whose encoding or layout cannot be read.
    """
    if kind == "joint_state":
        return joint_state_from_message(msg)
    if kind == "navsatfix":
        return navsatfix_from_message(msg)
    if kind == "image":
        return image_from_message(msg)
    if kind == "camera_info":
        return camera_info_from_message(msg)
    stamp = seconds_from_stamp(msg.header.stamp)
    frame = msg.header.frame_id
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
            msg.child_frame_id,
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
        msg.header.frame_id,
        _vec(msg.pose.pose.position),
        _quat(msg.pose.pose.orientation),
        _mat(msg.pose.covariance, 6),
    )


def transforms_from_message(msg: TFMessage) -> list[StampedTransform]:
    """Every transform of a ``tf2_msgs/TFMessage`` (``/tf`` or ``/tf_static``)."""
    return [
        StampedTransform(
            seconds_from_stamp(tf.header.stamp),
            tf.header.frame_id,
            tf.child_frame_id,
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


def _set_vec(target: Any, values: Any) -> None:
    target.x, target.y, target.z = (float(v) for v in np.asarray(values, dtype=np.float64)[:3])


def _set_quat(target: Any, values: Any) -> None:
    q = np.asarray(values, dtype=np.float64)
    target.x, target.y, target.z, target.w = (float(v) for v in q[:4])


def _flat(values: Any) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=np.float64).ravel()]


def _header(msg: Any, stamp_s: float, frame_id: str) -> None:
    msg.header.stamp = stamp_from_seconds(stamp_s)
    msg.header.frame_id = frame_id


def _imu_message(s: ImuSample) -> Imu:
    msg = Imu()
    _header(msg, s.stamp_s, s.frame_id)
    _set_quat(msg.orientation, s.quat_xyzw)
    msg.orientation_covariance = _flat(s.orientation_cov)
    _set_vec(msg.angular_velocity, s.angular_velocity)
    msg.angular_velocity_covariance = _flat(s.angular_velocity_cov)
    _set_vec(msg.linear_acceleration, s.linear_acceleration)
    msg.linear_acceleration_covariance = _flat(s.linear_acceleration_cov)
    return msg


def _odometry_sample_message(s: OdometrySample) -> Odometry:
    msg = Odometry()
    _header(msg, s.stamp_s, s.frame_id)
    msg.child_frame_id = s.child_frame_id
    _set_vec(msg.pose.pose.position, s.position_xyz)
    _set_quat(msg.pose.pose.orientation, s.quat_xyzw)
    msg.pose.covariance = _flat(s.pose_cov)
    _set_vec(msg.twist.twist.linear, s.linear_velocity)
    _set_vec(msg.twist.twist.angular, s.angular_velocity)
    msg.twist.covariance = _flat(s.twist_cov)
    return msg


def _pose_message(s: PoseSample) -> PoseWithCovarianceStamped:
    msg = PoseWithCovarianceStamped()
    _header(msg, s.stamp_s, s.frame_id)
    _set_vec(msg.pose.pose.position, s.position_xyz)
    _set_quat(msg.pose.pose.orientation, s.quat_xyzw)
    msg.pose.covariance = _flat(s.pose_cov)
    return msg


def _twist_message(s: TwistSample) -> TwistWithCovarianceStamped:
    msg = TwistWithCovarianceStamped()
    _header(msg, s.stamp_s, s.frame_id)
    _set_vec(msg.twist.twist.linear, s.linear_velocity)
    _set_vec(msg.twist.twist.angular, s.angular_velocity)
    msg.twist.covariance = _flat(s.twist_cov)
    return msg


def _navsatfix_message(s: NavSatFixSample) -> NavSatFix:
    msg = NavSatFix()
    _header(msg, s.stamp_s, s.frame_id)
    msg.status = NavSatStatus(status=status_of_fix(s), service=int(s.service))
    msg.latitude, msg.longitude = float(s.latitude_deg), float(s.longitude_deg)
    msg.altitude = float(s.altitude_m)
    msg.position_covariance = _flat(s.position_cov)
    msg.position_covariance_type = int(s.cov_type)
    return msg


def _joint_state_message(s: JointStateSample) -> JointState:
    msg = JointState()
    _header(msg, s.stamp_s, "")
    msg.name = [str(name) for name in s.names]
    msg.position = _flat(s.positions_rad)
    msg.velocity = _flat(s.velocities_rad_s)
    return msg


def _laser_scan_message(s: LaserScanSample) -> LaserScan:
    msg = LaserScan()
    _header(msg, s.stamp_s, s.frame_id)
    ranges = np.asarray(s.ranges_m, dtype=np.float32).ravel()
    msg.angle_min = float(s.angle_min_rad)
    msg.angle_max = float(s.angle_min_rad) + max(ranges.size - 1, 0) * float(s.angle_increment_rad)
    msg.angle_increment = float(s.angle_increment_rad)
    msg.time_increment, msg.scan_time = float(s.time_increment_s), float(s.scan_time_s)
    msg.range_min, msg.range_max = float(s.range_min_m), float(s.range_max_m)
    msg.ranges = ranges.tolist()
    msg.intensities = np.asarray(s.intensities, dtype=np.float32).ravel().tolist()
    return msg


def _camera_info_message(s: CameraInfoSample) -> CameraInfo:
    msg = CameraInfo()
    _header(msg, s.stamp_s, s.frame_id)
    msg.height, msg.width = int(s.height), int(s.width)
    msg.distortion_model = s.distortion_model
    k = np.asarray(s.K, dtype=np.float64).reshape(3, 3)
    msg.D = _flat(s.D)
    msg.K = _flat(k)
    msg.R = _flat(np.eye(3))
    msg.P = _flat(np.hstack([k, np.zeros((3, 1))]))
    msg.roi = RegionOfInterest()
    return msg


def _image_message(s: ImageSample) -> Image:
    pixels = np.ascontiguousarray(s.data)
    msg = Image()
    _header(msg, s.stamp_s, s.frame_id)
    msg.height, msg.width = int(pixels.shape[0]), int(pixels.shape[1])
    msg.encoding = s.encoding
    msg.is_bigendian = int(sys.byteorder == "big")
    msg.step = int(pixels.nbytes // max(msg.height, 1))
    msg.data = pixels.tobytes()
    return msg


_TO_MESSAGE: dict[type, Callable[[Any], Any]] = {
    ImuSample: _imu_message,
    OdometrySample: _odometry_sample_message,
    PoseSample: _pose_message,
    TwistSample: _twist_message,
    NavSatFixSample: _navsatfix_message,
    JointStateSample: _joint_state_message,
    LaserScanSample: _laser_scan_message,
    CameraInfoSample: _camera_info_message,
    ImageSample: _image_message,
}


def message_from_sample(sample: object) -> Any:
    """The ROS 1 message of a :mod:`vinenav.types` sample (class: :data:`MESSAGE_CLASS_OF_SAMPLE`).

    Raises:
        TypeError: a sample class with no ROS 1 message.
    """
    convert = _TO_MESSAGE.get(type(sample))
    if convert is None:
        raise TypeError(f"no ROS 1 message for {type(sample).__name__}")
    return convert(sample)


def static_tf_message(transforms: Sequence[StaticTransform], stamp_s: float) -> TFMessage:
    """``/tf_static``: every fixed transform ``T_parent_child``, stamped ``stamp_s``."""
    out = []
    for tf in transforms:
        entry = TransformStamped()
        entry.header.stamp = stamp_from_seconds(stamp_s)
        entry.header.frame_id = tf.parent_frame
        entry.child_frame_id = tf.child_frame
        _set_vec(entry.transform.translation, tf.translation_xyz)
        _set_quat(entry.transform.rotation, tf.quat_xyzw)
        out.append(entry)
    return TFMessage(transforms=out)


def clock_message(stamp_s: float) -> Clock:
    """``rosgraph_msgs/Clock`` at ``stamp_s`` (s)."""
    return Clock(clock=stamp_from_seconds(stamp_s))


def joint_state_from_message(msg: JointState) -> JointStateSample:
    """A ``sensor_msgs/JointState`` (wheel angles, rad; rates, rad/s)."""
    return JointStateSample(
        seconds_from_stamp(msg.header.stamp),
        tuple(str(name) for name in msg.name),
        np.asarray(msg.position, dtype=np.float64),
        np.asarray(msg.velocity, dtype=np.float64),
    )


def navsatfix_from_message(msg: NavSatFix) -> NavSatFixSample:
    """A ``sensor_msgs/NavSatFix`` (raw fields; the GGA quality is left for the GNSS stage)."""
    return NavSatFixSample(
        seconds_from_stamp(msg.header.stamp),
        msg.header.frame_id,
        float(msg.latitude),
        float(msg.longitude),
        float(msg.altitude),
        int(msg.status.status),
        _mat(msg.position_covariance, 3),
        int(msg.position_covariance_type),
        None,
        int(msg.status.service),
    )


def image_from_message(msg: Image) -> ImageSample:
    """A ``sensor_msgs/Image``: its pixels as a new native-order array (the bag reader's codec,
    :func:`~vinenav.io.rosbag.images.pixels_from_image`).

    Raises:
        InputError: an unsupported encoding, or ``step``/``data`` too short for the size.
    """
    return ImageSample(
        seconds_from_stamp(msg.header.stamp),
        msg.header.frame_id,
        msg.encoding,
        pixels_from_image(msg),
    )


def camera_info_from_message(msg: CameraInfo) -> CameraInfoSample:
    """A ``sensor_msgs/CameraInfo`` (size, K as a matrix, D, the distortion model)."""
    return CameraInfoSample(
        seconds_from_stamp(msg.header.stamp),
        msg.header.frame_id,
        int(msg.width),
        int(msg.height),
        _mat(msg.K, 3),
        np.asarray(msg.D, dtype=np.float64),
        msg.distortion_model,
    )
