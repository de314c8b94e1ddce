"""Conversion between vinenav samples and ``rosbags`` message objects.

Writing builds ROS 2 Humble messages (:func:`message_from_sample`); reading accepts the objects
``rosbags`` deserialises from a bag's own definitions, ROS 1 or ROS 2 (:func:`sample_from_message`),
with message types spelled the ROS 2 way (``sensor_msgs/msg/Imu``). The field mappings are the
transport-free :mod:`~vinenav.io.rosbag.builder` and :mod:`~vinenav.io.rosbag.fields` (the live
ROS 1 node uses them too); stamps follow :mod:`vinenav.io.rosbag.time`.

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

from collections.abc import Callable, Sequence
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.typesys.store import Typestore

from vinenav.errors import InputError
from vinenav.io.rosbag.builder import MessageBuilder
from vinenav.io.rosbag.fields import SampleReader
from vinenav.io.rosbag.msgtypes import (
    CAMERA_INFO,
    IMAGE,
    IMU,
    JOINT_STATE,
    LASER_SCAN,
    MSGTYPE_OF_SAMPLE,
    NAVSATFIX,
    ODOMETRY,
    POSE,
    SAMPLE_MSGTYPES,
    TWIST,
    Sample,
)
from vinenav.io.rosbag.open import humble_typestore
from vinenav.io.rosbag.time import seconds_from_time, time_from_seconds
from vinenav.recording import normalise_frame
from vinenav.types import StaticTransform


class _RosbagsKit:
    """ROS 2 Humble message objects of ``rosbags`` (numpy arrays, ``sec``/``nanosec`` stamps)."""

    camera_matrices = ("d", "k", "r", "p")

    def __init__(self, typestore: Typestore) -> None:
        self.types = typestore.types

    def new(self, msgtype: str, **fields: Any) -> Any:
        return self.types[msgtype](**fields)

    def time(self, stamp_s: float) -> Any:
        sec, nanosec = time_from_seconds(stamp_s)
        return self.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)

    def array(self, values: NDArray[Any]) -> Any:
        return values

    def data(self, data: NDArray[np.uint8]) -> Any:
        return data


@cache
def _builder() -> MessageBuilder:
    return MessageBuilder(_RosbagsKit(humble_typestore()))


def message_from_sample(sample: Sample) -> tuple[str, Any]:
    """The ROS 2 Humble message type and message object for ``sample``.

    Raises:
        InputError: not a vinenav sample, or a field of the wrong shape, dtype or value (the
            error's ``field`` names it).
    """
    msgtype = MSGTYPE_OF_SAMPLE.get(type(sample))
    if msgtype is None:
        raise InputError(f"cannot write a {type(sample).__name__} as a ROS message")
    return msgtype, _builder().build(sample)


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
