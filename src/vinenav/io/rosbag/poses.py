"""A pose topic of a ROS bag as a :class:`~vinenav.types.Trajectory`.

A pose topic (``nav_msgs/msg/Odometry``, ``geometry_msgs/msg/PoseStamped`` or
``geometry_msgs/msg/PoseWithCovarianceStamped``) becomes a trajectory of ``T_frame_body`` with
``frame`` the ``header.frame_id`` of the first message: stamps are the header stamps in float64
seconds (:func:`~vinenav.io.rosbag.time.seconds_from_nanoseconds`), positions in metres,
orientations as unit quaternions xyzw, ordered by stamp.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from operator import attrgetter
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vinenav.errors import InputError
from vinenav.io.rosbag.msgtypes import ODOMETRY, POSE
from vinenav.io.rosbag.open import PathLike, bag_of, open_bags
from vinenav.io.rosbag.read import read_records, select_connections
from vinenav.io.rosbag.time import NS_PER_S, seconds_from_nanoseconds
from vinenav.types import Trajectory

logger = logging.getLogger(__name__)

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"

_POSE_OF: dict[str, Callable[[Any], Any]] = {
    ODOMETRY: attrgetter("pose.pose"),
    POSE_STAMPED: attrgetter("pose"),
    POSE: attrgetter("pose.pose"),
}

POSE_MSGTYPES: tuple[str, ...] = tuple(_POSE_OF)
"""Message types :func:`read_pose_topic` reads, each holding a header and a pose."""

# Quaternions shorter than this cannot be normalised (the bound of geometry.check_quats_xyzw).
_MIN_QUAT_NORM = 1e-12


@dataclass(frozen=True)
class _Samples:
    """The poses of one topic in bag order.

    Attributes:
        stamps_ns: (N,) header stamps, integer nanoseconds.
        poses: (N, 7) position xyz (m) then orientation quaternion xyzw, as stored.
        frame_id: ``header.frame_id`` of the first message.
    """

    stamps_ns: NDArray[np.int64]
    poses: NDArray[np.float64]
    frame_id: str


def _samples(records: Iterator[tuple[str, Any]]) -> _Samples:
    """Stamps, poses and the first frame id of ``(msgtype, message)`` records."""
    stamps_ns: list[int] = []
    poses: list[tuple[float, ...]] = []
    frame_id = ""
    for msgtype, message in records:
        header = message.header
        if not stamps_ns:
            frame_id = header.frame_id
        stamps_ns.append(header.stamp.sec * NS_PER_S + header.stamp.nanosec)
        pose = _POSE_OF[msgtype](message)
        p, q = pose.position, pose.orientation
        poses.append((p.x, p.y, p.z, q.x, q.y, q.z, q.w))
    return _Samples(
        np.array(stamps_ns, dtype=np.int64),
        np.array(poses, dtype=np.float64).reshape(len(poses), 7),
        frame_id,
    )


def _check_poses(samples: _Samples, bag: Path, topic: str) -> None:
    """Raise at the first message (bag order) whose pose holds NaN/inf or a zero quaternion."""
    poses = samples.poses
    bad = ~np.all(np.isfinite(poses), axis=1)
    bad |= np.linalg.norm(poses[:, 3:], axis=1) < _MIN_QUAT_NORM
    if np.any(bad):
        index = int(np.flatnonzero(bad)[0])
        position = ", ".join(map(repr, poses[index, :3].tolist()))
        orientation = ", ".join(map(repr, poses[index, 3:].tolist()))
        raise InputError(
            f"message {index} (0-based, bag order) has an invalid pose: position ({position}), "
            f"orientation xyzw ({orientation}); expected finite values and a non-zero quaternion",
            path=bag,
            field=topic,
        )


def _sorted_unique(
    samples: _Samples, bag: Path, topic: str
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Indices ordering the samples by stamp (stable), dropping repeated stamps, and the stamps.

    A stamp repeats if it equals its predecessor as float64 seconds (exact duplicates, and the
    rare distinct nanosecond stamps closer than float64 resolution); the first message in bag
    order is kept and the number dropped is logged as a warning.
    """
    order = np.argsort(samples.stamps_ns, kind="stable")
    stamps_s = np.array([seconds_from_nanoseconds(ns) for ns in samples.stamps_ns[order].tolist()])
    keep = np.ones(order.size, dtype=bool)
    keep[1:] = np.diff(stamps_s) > 0.0
    dropped = int(order.size - np.count_nonzero(keep))
    if dropped:
        logger.warning(
            "%s: topic %s: dropped %d message(s) whose header stamp repeats an earlier one "
            "(kept the first)",
            bag,
            topic,
            dropped,
        )
    return order[keep], stamps_s[keep]


def read_pose_topic(path: PathLike, topic: str, name: str | None = None) -> Trajectory:
    """Read the poses published on ``topic`` as a trajectory ordered by header stamp.

    Messages are sorted by ``header.stamp`` (stable, so bag order breaks ties); of messages with
    the same stamp only the first is kept, and a warning logs how many were dropped.

    Args:
        path: a ROS 1 ``.bag`` file, a ROS 2 bag directory or storage file.
        topic: a topic of type ``nav_msgs/msg/Odometry`` (``pose.pose``),
            ``geometry_msgs/msg/PoseStamped`` (``pose``) or
            ``geometry_msgs/msg/PoseWithCovarianceStamped`` (``pose.pose``).
        name: the trajectory's label; default the topic without its leading ``/`` and with the
            other ``/`` replaced by ``_`` (``/odometry/filtered`` -> ``odometry_filtered``).

    Returns:
        Stamps in seconds (the float64 nearest ``sec + nanosec·1e-9``), positions in metres,
        quaternions xyzw; ``frame_id`` is the ``header.frame_id`` of the first message in bag order.

    Raises:
        InputError: missing path, not a readable bag (missing, damaged or truncated files; the
            message carries rosbags' own), topic absent (the bag's topics are listed), unsupported
            message type, no messages, or a pose with NaN/inf or a zero quaternion (the message's
            index is named). ``path`` is the bag, ``field`` the topic.
    """
    with open_bags(path) as reader:
        bag = bag_of(reader)
        connections = select_connections(reader, [topic], POSE_MSGTYPES)
        records = read_records(reader, connections)
        samples = _samples((connection.msgtype, message) for connection, _, _, message in records)
    if samples.stamps_ns.size == 0:
        raise InputError("topic has no messages", path=bag, field=topic)
    _check_poses(samples, bag, topic)
    order, stamps_s = _sorted_unique(samples, bag, topic)
    poses = samples.poses[order]
    label = topic.strip("/").replace("/", "_") if name is None else name
    return Trajectory(stamps_s, poses[:, :3], poses[:, 3:], name=label, frame_id=samples.frame_id)
