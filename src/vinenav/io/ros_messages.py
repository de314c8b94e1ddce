"""Sensor messages of ROS 1 and ROS 2 bags as vinenav types, for the fusion stage.

Read: ``sensor_msgs/Imu``, ``nav_msgs/Odometry``, ``geometry_msgs/PoseWithCovarianceStamped`` and
``geometry_msgs/TwistWithCovarianceStamped`` become :class:`~vinenav.types.ImuSample`,
:class:`~vinenav.types.OdometrySample`, :class:`~vinenav.types.PoseSample` and
:class:`~vinenav.types.TwistSample` (header stamps in float seconds, covariances as matrices),
yielded in the order the bag recorded them across all topics and bags (record time = arrival
time); ``/tf_static`` (``tf2_msgs/TFMessage``) becomes :class:`~vinenav.types.StaticTransform` s.
Writing bags is :mod:`vinenav.io.raw_bags`' job.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from vinenav.errors import InputError
from vinenav.types import ImuSample, OdometrySample, PoseSample, StaticTransform, TwistSample

PathLike = str | os.PathLike[str]
Sample = ImuSample | OdometrySample | PoseSample | TwistSample
IMU, ODOMETRY = "sensor_msgs/msg/Imu", "nav_msgs/msg/Odometry"
POSE, TWIST = (
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "geometry_msgs/msg/TwistWithCovarianceStamped",
)
TF = "tf2_msgs/msg/TFMessage"
SENSOR_MSGTYPES = (IMU, ODOMETRY, POSE, TWIST)
_NS = 1e-9
_NS_PER_S = 1_000_000_000


@dataclass(frozen=True, eq=False)
class BagMessage:
    """One sensor message: its topic, when the bag recorded it (s) and the converted sample."""

    topic: str
    receive_s: float
    sample: Sample


def seconds_from_time(sec: int, nanosec: int) -> float:
    """The float64 nearest to ``sec + nanosec·1e-9`` seconds (correctly rounded)."""
    return (int(sec) * _NS_PER_S + int(nanosec)) / _NS_PER_S


def _stamp(header: Any) -> float:
    return seconds_from_time(header.stamp.sec, header.stamp.nanosec)


def _vec(v: Any) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=np.float64)


def _quat(q: Any) -> np.ndarray:
    return np.array([q.x, q.y, q.z, q.w], dtype=np.float64)


def _mat(values: Any, n: int) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).reshape(n, n).copy()


def sample_from_message(msg: Any, msgtype: str) -> Sample:
    """Convert one deserialised message of a supported type into a vinenav sample."""
    if msgtype == IMU:
        return ImuSample(
            _stamp(msg.header),
            msg.header.frame_id,
            _quat(msg.orientation),
            _mat(msg.orientation_covariance, 3),
            _vec(msg.angular_velocity),
            _mat(msg.angular_velocity_covariance, 3),
            _vec(msg.linear_acceleration),
            _mat(msg.linear_acceleration_covariance, 3),
        )
    if msgtype == ODOMETRY:
        pose, twist = msg.pose, msg.twist
        return OdometrySample(
            _stamp(msg.header),
            msg.header.frame_id,
            msg.child_frame_id,
            _vec(pose.pose.position),
            _quat(pose.pose.orientation),
            _mat(pose.covariance, 6),
            _vec(twist.twist.linear),
            _vec(twist.twist.angular),
            _mat(twist.covariance, 6),
        )
    if msgtype == POSE:
        return PoseSample(
            _stamp(msg.header),
            msg.header.frame_id,
            _vec(msg.pose.pose.position),
            _quat(msg.pose.pose.orientation),
            _mat(msg.pose.covariance, 6),
        )
    if msgtype == TWIST:
        return TwistSample(
            _stamp(msg.header),
            msg.header.frame_id,
            _vec(msg.twist.twist.linear),
            _vec(msg.twist.twist.angular),
            _mat(msg.twist.covariance, 6),
        )
    raise ValueError(f"unsupported message type {msgtype}")


def _open(paths: Sequence[PathLike]) -> AnyReader:
    bags = [Path(p) for p in paths]
    if not bags:
        raise InputError("no bag given")
    for bag in bags:
        if not bag.exists():
            raise InputError("no such bag file or directory", path=bag)
    try:
        reader = AnyReader(bags, default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as exc:
        raise InputError(
            f"not a readable ROS bag ({type(exc).__name__}: {exc})", path=bags[0]
        ) from exc
    return reader


def read_sensor_messages(
    paths: Sequence[PathLike], topics: Iterable[str], allow_missing: bool = False
) -> Iterator[BagMessage]:
    """The messages of ``topics`` in record order across topics and bags.

    Args:
        paths: ROS 1 ``.bag`` files or ROS 2 bag directories (read together, merged in time).
        topics: the topics to read; each must hold one of :data:`SENSOR_MSGTYPES`.
        allow_missing: skip topics absent from the bags instead of raising.

    Raises:
        InputError: missing or unreadable bag, a topic not in the bags (names the topic) or of an
            unsupported type.
    """
    reader = _open(paths)
    where = Path(paths[0])
    try:
        available = reader.topics
        wanted = []
        for topic in dict.fromkeys(topics):
            if topic not in available:
                if allow_missing:
                    continue
                listing = ", ".join(sorted(available)) or "none"
                raise InputError(
                    f"topic not in the bag(s); topics are: {listing}", path=where, field=topic
                )
            for conn in available[topic].connections:
                if conn.msgtype not in SENSOR_MSGTYPES:
                    raise InputError(
                        f"unsupported message type {conn.msgtype}; expected one of "
                        f"{', '.join(SENSOR_MSGTYPES)}",
                        path=where,
                        field=topic,
                    )
                wanted.append(conn)
        if not wanted:
            return  # (rosbags reads every connection when given none)
        for conn, timestamp, raw in reader.messages(connections=wanted):
            try:
                msg = reader.deserialize(raw, conn.msgtype)
            except Exception as exc:
                raise InputError(
                    f"cannot decode a message ({exc})", path=where, field=conn.topic
                ) from exc
            yield BagMessage(conn.topic, timestamp * _NS, sample_from_message(msg, conn.msgtype))
    finally:
        reader.close()


def bag_time_range(paths: Sequence[PathLike]) -> tuple[float, float]:
    """First and last record times of the bags, seconds."""
    reader = _open(paths)
    try:
        return reader.start_time * _NS, reader.end_time * _NS
    finally:
        reader.close()


def read_static_transforms(
    paths: Sequence[PathLike], topic: str = "/tf_static"
) -> list[StaticTransform]:
    """Every transform published on ``topic`` (none if the topic is absent), later ones last."""
    reader = _open(paths)
    try:
        if topic not in reader.topics:
            return []
        out: list[StaticTransform] = []
        conns = [c for c in reader.topics[topic].connections if c.msgtype == TF]
        for conn, _, raw in reader.messages(connections=conns):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            for tf in msg.transforms:
                out.append(
                    StaticTransform(
                        tf.header.frame_id,
                        tf.child_frame_id,
                        _vec(tf.transform.translation),
                        _quat(tf.transform.rotation),
                    )
                )
        return out
    finally:
        reader.close()
