"""Pose topics of ROS bags, read with the ``rosbags`` library.

Supported containers: ROS 1 ``.bag`` files and ROS 2 bags (a directory with ``metadata.yaml`` and
sqlite3 ``.db3`` or ``.mcap`` storage, or a single storage file). Message types are named the ROS 2
way (``nav_msgs/msg/Odometry``); rosbags normalises ROS 1 names. Bags without embedded message
definitions are decoded with the ROS 2 Humble types.

A pose topic becomes a :class:`~vinenav.types.Trajectory` of ``T_frame_body`` with ``frame`` the
``header.frame_id`` of the first message: stamps are the header stamps in float64 seconds,
positions in metres, orientations as unit quaternions xyzw.
"""

from __future__ import annotations

import itertools
import logging
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache
from operator import attrgetter
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection, TopicInfo
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from vinenav.errors import InputError
from vinenav.types import Trajectory

logger = logging.getLogger(__name__)

PathLike = str | os.PathLike[str]

_POSE_OF: dict[str, Callable[[Any], Any]] = {
    "nav_msgs/msg/Odometry": attrgetter("pose.pose"),
    "geometry_msgs/msg/PoseStamped": attrgetter("pose"),
    "geometry_msgs/msg/PoseWithCovarianceStamped": attrgetter("pose.pose"),
}

SUPPORTED_MSGTYPES: tuple[str, ...] = tuple(_POSE_OF)
"""Message types :func:`read_pose_topic` reads, each holding a header and a pose."""

# Quaternions shorter than this cannot be normalised (the bound of geometry.check_quats_xyzw).
_MIN_QUAT_NORM = 1e-12
_NS_PER_S = 1_000_000_000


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


@cache
def _default_typestore() -> Typestore:
    """Types for ROS 2 bags that carry no message definitions."""
    return get_typestore(Stores.ROS2_HUMBLE)


@contextmanager
def reading_bag(path: Path, topic: str | None = None, index: int | None = None) -> Iterator[None]:
    """Turn any failure of rosbags while parsing ``path`` into an :class:`InputError`.

    rosbags reports damaged files with its own errors but also with builtin ones (a truncated
    record can surface as ``OverflowError``, random bytes as ``UnicodeDecodeError``), so every
    ``Exception`` raised inside this block is taken to describe the file. Keep the block to
    rosbags calls.

    Args:
        path: the bag.
        topic: the topic being read, if any (the error's field).
        index: the 0-based index of the topic's message being read, if any.
    """
    try:
        yield
    except Exception as exc:
        where = "" if index is None else f" at message {index} (0-based) of the topic"
        raise InputError(
            f"not a readable ROS bag{where} ({type(exc).__name__}: {exc})", path=path, field=topic
        ) from exc


@contextmanager
def open_bag(path: PathLike) -> Iterator[tuple[Path, AnyReader]]:
    """The bag at ``path`` opened for reading, with its path."""
    bag = Path(path)
    if not bag.exists():
        raise InputError("no such bag file or directory", path=bag)
    with reading_bag(bag):
        reader = AnyReader([bag], default_typestore=_default_typestore())
        reader.open()
    try:
        yield bag, reader
    finally:
        reader.close()


def _msgtypes(topics: dict[str, TopicInfo]) -> dict[str, str]:
    """Topic -> message type (types joined by ``", "`` if a topic has several)."""
    return {
        topic: ", ".join(sorted({c.msgtype for c in info.connections}))
        for topic, info in topics.items()
    }


def list_topics(path: PathLike) -> dict[str, str]:
    """The topics of a bag and their message types, sorted by topic.

    Args:
        path: a ROS 1 ``.bag`` file, a ROS 2 bag directory or storage file.

    Returns:
        Topic -> message type (ROS 2 spelling, e.g. ``nav_msgs/msg/Odometry``); a topic recorded
        with several types maps to them joined by ``", "``.

    Raises:
        InputError: missing path, or not a readable bag.
    """
    with open_bag(path) as (_, reader):
        return _msgtypes(reader.topics)


def _describe(msgtypes: dict[str, str]) -> str:
    """Topics with their types, for messages."""
    return ", ".join(f"{topic} ({kind})" for topic, kind in msgtypes.items()) or "none"


def _connections(reader: AnyReader, bag: Path, topic: str) -> tuple[list[Connection], str]:
    """The connections of ``topic`` and its message type; raise if absent or unsupported."""
    topics = reader.topics
    msgtypes = _msgtypes(topics)
    if topic not in msgtypes:
        raise InputError(
            f"topic not in bag; its topics are: {_describe(msgtypes)}", path=bag, field=topic
        )
    msgtype = msgtypes[topic]
    if msgtype not in _POSE_OF:
        raise InputError(
            f"unsupported message type {msgtype}; expected one of {', '.join(SUPPORTED_MSGTYPES)}",
            path=bag,
            field=topic,
        )
    return list(topics[topic].connections), msgtype


def _messages(
    reader: AnyReader, bag: Path, topic: str, connections: Sequence[Connection]
) -> Iterator[Any]:
    """The deserialised messages of ``topic`` (its ``connections``) in bag order."""
    raw_messages = reader.messages(connections=connections)
    for index in itertools.count():
        with reading_bag(bag, topic, index):
            item = next(raw_messages, None)
            if item is None:
                return
            connection, _, rawdata = item
            message = reader.deserialize(rawdata, connection.msgtype)
        yield message


def _samples(messages: Iterator[Any], pose_of: Callable[[Any], Any]) -> _Samples:
    """Stamps, poses and the first frame id of ``messages``."""
    stamps_ns: list[int] = []
    poses: list[tuple[float, ...]] = []
    frame_id = ""
    for message in messages:
        header = message.header
        if not stamps_ns:
            frame_id = header.frame_id
        stamps_ns.append(header.stamp.sec * _NS_PER_S + header.stamp.nanosec)
        pose = pose_of(message)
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
    stamps_s = samples.stamps_ns[order] / 1e9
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
        Stamps in seconds (``(sec * 10**9 + nanosec) / 1e9``), positions in metres, quaternions
        xyzw; ``frame_id`` is the ``header.frame_id`` of the first message in bag order.

    Raises:
        InputError: missing path, not a readable bag (missing, damaged or truncated files; the
            message carries rosbags' own), topic absent (the bag's topics are listed), unsupported
            message type, no messages, or a pose with NaN/inf or a zero quaternion (the message's
            index is named). ``path`` is the bag, ``field`` the topic.
    """
    with open_bag(path) as (bag, reader):
        connections, msgtype = _connections(reader, bag, topic)
        samples = _samples(_messages(reader, bag, topic, connections), _POSE_OF[msgtype])
    if samples.stamps_ns.size == 0:
        raise InputError("topic has no messages", path=bag, field=topic)
    _check_poses(samples, bag, topic)
    order, stamps_s = _sorted_unique(samples, bag, topic)
    poses = samples.poses[order]
    label = topic.strip("/").replace("/", "_") if name is None else name
    return Trajectory(stamps_s, poses[:, :3], poses[:, 3:], name=label, frame_id=samples.frame_id)
