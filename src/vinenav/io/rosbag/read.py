"""Reading ROS bags: topics, samples in record order, static transforms, time range, metadata.

Every function takes one bag or several read together (:data:`~vinenav.io.rosbag.open.BagPaths`),
opens them with :func:`~vinenav.io.rosbag.open.open_bags` and raises its one error,
:class:`~vinenav.errors.InputError` naming the bag, the topic (``field``) and, for a message that
cannot be read, its 0-based index in the topic. Messages are converted by
:mod:`vinenav.io.rosbag.convert`; a pose topic as a trajectory is :mod:`vinenav.io.rosbag.poses`.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from rosbags.interfaces import Connection, TopicInfo

from vinenav.errors import InputError
from vinenav.io.rosbag.convert import sample_from_message, static_transforms_from_message
from vinenav.io.rosbag.msgtypes import (
    SAMPLE_MSGTYPES,
    SENSOR_MSGTYPES,
    TF_MESSAGE,
    Sample,
    SensorSample,
)
from vinenav.io.rosbag.open import (
    BagPaths,
    BagSet,
    PathLike,
    bag_of,
    bag_paths,
    open_bags,
    reading,
)
from vinenav.io.rosbag.time import record_seconds
from vinenav.io.yaml_files import load_yaml
from vinenav.recording import TF_STATIC_TOPIC
from vinenav.types import ImuSample, OdometrySample, PoseSample, StaticTransform, TwistSample

S = TypeVar("S", bound=Sample)


@dataclass(frozen=True, eq=False)
class BagMessage(Generic[S]):
    """One recorded message: its topic, when the bag recorded it and the converted sample.

    Attributes:
        topic: the topic it was recorded on.
        receive_s: record (log) time, seconds (:func:`~vinenav.io.rosbag.time.record_seconds`):
            when the recorder received it, which the fusion stage takes as its arrival time.
        sample: the message as a vinenav sample (its header stamp is ``sample.stamp_s``).
    """

    topic: str
    receive_s: float
    sample: S


def _msgtypes(topics: dict[str, TopicInfo]) -> dict[str, str]:
    """Topic -> message type (types joined by ``", "`` if a topic has several)."""
    return {
        topic: ", ".join(sorted({c.msgtype for c in info.connections}))
        for topic, info in topics.items()
    }


def describe_topics(msgtypes: dict[str, str]) -> str:
    """Topics with their types, ``/a (type), /b (type)``, for error messages (``none`` if none)."""
    return ", ".join(f"{topic} ({kind})" for topic, kind in msgtypes.items()) or "none"


def list_topics(paths: BagPaths) -> dict[str, str]:
    """The topics of the bag(s) and their message types, sorted by topic.

    Returns:
        Topic -> message type (ROS 2 spelling, e.g. ``nav_msgs/msg/Odometry``); a topic recorded
        with several types maps to them joined by ``", "``.

    Raises:
        InputError: missing path, or not a readable bag.
    """
    with open_bags(paths) as reader:
        return _msgtypes(reader.topics)


def select_connections(
    reader: BagSet,
    topics: Iterable[str] | None,
    msgtypes: Collection[str],
    allow_missing: bool = False,
) -> list[Connection]:
    """The connections to read: those of ``topics`` (each checked), or of every topic whose
    type is one of ``msgtypes`` (the others skipped) when ``topics`` is ``None``.

    Raises:
        InputError: a topic not in the bag(s) (unless ``allow_missing``; the bag's topics are
            listed), or of a type not in ``msgtypes``; ``field`` is the topic.
    """
    if topics is None:
        return [c for c in reader.connections if c.msgtype in msgtypes]
    available = reader.topics
    chosen: list[Connection] = []
    for topic in dict.fromkeys(topics):
        if topic not in available:
            if allow_missing:
                continue
            raise InputError(
                f"topic not in bag; its topics are: {describe_topics(_msgtypes(available))}",
                path=bag_of(reader),
                field=topic,
            )
        for connection in available[topic].connections:
            if connection.msgtype not in msgtypes:
                hint = (
                    " (read it with read_static_transforms)"
                    if connection.msgtype == TF_MESSAGE
                    else ""
                )
                raise InputError(
                    f"unsupported message type {connection.msgtype}{hint}; expected one of "
                    f"{', '.join(msgtypes)}",
                    path=bag_of(reader, connection),
                    field=topic,
                )
            chosen.append(connection)
    return chosen


def read_records(
    reader: BagSet, connections: Sequence[Connection]
) -> Iterator[tuple[Connection, int, int, Any]]:
    """``(connection, log_ns, index, message)`` of every message of ``connections``, in record
    order, deserialised one at a time as the iterator advances; ``index`` is the message's
    0-based position in its topic.

    Raises:
        InputError: a record or message that cannot be read: names its bag, and the topic and
            index when known (a damaged record of several topics names none).
    """
    if not connections:
        return  # (rosbags reads every connection when given none)
    topics = {c.topic for c in connections}
    only = next(iter(topics)) if len(topics) == 1 else None
    counts = dict.fromkeys(topics, 0)
    # A record that cannot be read is of the one bag holding every connection, else of the first.
    one_bag = len({id(c.owner) for c in connections}) == 1
    where = bag_of(reader, connections[0] if one_bag else None)
    with reading(where, only):
        records = reader.messages(connections)
    while True:
        with reading(where, only, None if only is None else counts[only]):
            item = next(records, None)
        if item is None:
            return
        connection, log_ns, raw = item
        index = counts[connection.topic]
        with reading(bag_of(reader, connection), connection.topic, index):
            message = reader.deserialize(raw, connection)
        counts[connection.topic] = index + 1
        yield connection, log_ns, index, message


def read_samples(
    paths: BagPaths,
    topics: Iterable[str] | None = None,
    *,
    msgtypes: Collection[str] = SAMPLE_MSGTYPES,
    allow_missing: bool = False,
) -> Iterator[BagMessage[Sample]]:
    """Every message of ``topics`` as a :class:`BagMessage`, in record order across topics and
    bags (record time = arrival time; ties keep the bags' order).

    Messages are decoded one at a time as the iterator advances (nothing is preloaded).

    Args:
        paths: ROS 1 ``.bag`` files or a ROS 2 bag (directory or storage file, sqlite3 or MCAP);
            several are merged by record time.
        topics: the topics to read (repeats ignored); ``None`` reads every topic whose type is
            one of ``msgtypes`` and skips the others (``/tf_static``, logs…).
        msgtypes: the message types accepted (default: every type
            :mod:`~vinenav.io.rosbag.convert` converts).
        allow_missing: skip requested topics absent from the bags instead of raising.

    Raises:
        InputError: missing or unreadable bag (damaged, truncated), a requested topic absent
            (the bag's topics are listed) or of a type not in ``msgtypes`` (named), or a
            message that cannot be decoded; ``path`` is the bag, ``field`` the topic when known.
    """
    with open_bags(paths) as reader:
        connections = select_connections(reader, topics, msgtypes, allow_missing)
        for connection, log_ns, index, message in read_records(reader, connections):
            try:
                sample = sample_from_message(message, connection.msgtype)
            except InputError as exc:
                raise InputError(
                    f"message {index} (0-based) of the topic: {exc.reason}",
                    path=bag_of(reader, connection),
                    field=connection.topic,
                ) from exc
            yield BagMessage(connection.topic, record_seconds(log_ns), sample)


def read_sensor_messages(
    paths: BagPaths, topics: Iterable[str], allow_missing: bool = False
) -> Iterator[BagMessage[SensorSample]]:
    """The fusion stage's view of :func:`read_samples`: the messages of ``topics``, each one of
    ``sensor_msgs/Imu``, ``nav_msgs/Odometry``, ``geometry_msgs/PoseWithCovarianceStamped`` or
    ``geometry_msgs/TwistWithCovarianceStamped``, in record order.

    Raises:
        InputError: as :func:`read_samples`; a topic of another type is named.
    """
    sensors = read_samples(paths, topics, msgtypes=SENSOR_MSGTYPES, allow_missing=allow_missing)
    for message in sensors:
        sample = message.sample
        if isinstance(sample, ImuSample | OdometrySample | PoseSample | TwistSample):
            yield BagMessage(message.topic, message.receive_s, sample)


def read_static_transforms(paths: BagPaths, topic: str = TF_STATIC_TOPIC) -> list[StaticTransform]:
    """Every transform ``T_parent_child`` recorded on ``topic``, in record order (later ones
    last); none if the topic is absent.

    Raises:
        InputError: missing or unreadable bag, ``topic`` not of type ``tf2_msgs/msg/TFMessage``,
            or a message that cannot be decoded.
    """
    with open_bags(paths) as reader:
        if topic not in reader.topics:
            return []
        connections = list(reader.topics[topic].connections)
        wrong = sorted({c.msgtype for c in connections} - {TF_MESSAGE})
        if wrong:
            raise InputError(
                f"expected {TF_MESSAGE}, found {', '.join(wrong)}",
                path=bag_of(reader, connections[0]),
                field=topic,
            )
        out: list[StaticTransform] = []
        for connection, _, index, message in read_records(reader, connections):
            with reading(bag_of(reader, connection), topic, index):
                out.extend(static_transforms_from_message(message))
        return out


def bag_time_range(paths: BagPaths) -> tuple[float, float]:
    """First and last record times of the bag(s), seconds.

    Raises:
        InputError: missing path, or not a readable bag.
    """
    with open_bags(paths) as reader:
        return record_seconds(reader.start_time), record_seconds(reader.end_time)


def read_bag_metadata(path: PathLike) -> dict[str, str]:
    """The ``custom_data`` of a ROS 2 bag directory's ``metadata.yaml`` ({} if it has none).

    ROS 1 bags and bare storage files carry no such block and give {}.

    Raises:
        InputError: missing path, or a ``metadata.yaml`` that is not valid YAML.
    """
    (bag,) = bag_paths(path)
    meta = bag / "metadata.yaml"
    if not meta.is_file():
        return {}
    doc = load_yaml(meta, "bag metadata file")
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    custom = info.get("custom_data") if isinstance(info, dict) else None
    if not isinstance(custom, dict):
        return {}
    return {str(key): str(value) for key, value in custom.items()}
