"""The one error of the bag stack: every reader raises one InputError naming the bag (and the
topic, and the message's index, when they are known)."""

from __future__ import annotations

import shutil
import sqlite3
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from vinenav.errors import InputError
from vinenav.io.rosbag.poses import read_pose_topic
from vinenav.io.rosbag.read import (
    bag_time_range,
    list_topics,
    read_bag_metadata,
    read_samples,
    read_sensor_messages,
    read_static_transforms,
)

ODOM = "/jackal_velocity_controller/odom"

READERS: dict[str, Callable[[Any], object]] = {
    "list_topics": list_topics,
    "read_samples": lambda path: list(read_samples(path)),
    "read_samples_topic": lambda path: list(read_samples(path, [ODOM])),
    "read_sensor_messages": lambda path: list(read_sensor_messages(path, [ODOM])),
    "read_static_transforms": read_static_transforms,
    "bag_time_range": bag_time_range,
    "read_pose_topic": lambda path: read_pose_topic(path, ODOM),
}


def _one_error(read: Callable[[Any], object], path: Any) -> InputError:
    with pytest.raises(InputError) as excinfo:
        read(path)
    return excinfo.value


@pytest.mark.parametrize("reader", sorted(READERS))
def test_missing_bag_is_named(tmp_path: Path, reader: str) -> None:
    for path in (tmp_path / "absent.bag", tmp_path / "absent"):
        error = _one_error(READERS[reader], path)
        assert error.path == str(path)
        assert "no such bag file or directory" in str(error)


def test_missing_metadata_path_is_named(tmp_path: Path) -> None:
    error = _one_error(read_bag_metadata, tmp_path / "absent")
    assert error.path == str(tmp_path / "absent")


@pytest.mark.parametrize("reader", sorted(READERS))
def test_truncated_bag_is_named(test_data: Path, tmp_path: Path, reader: str) -> None:
    data = (test_data / "robot_localization" / "test2.bag").read_bytes()
    path = tmp_path / "half.bag"
    path.write_bytes(data[: len(data) // 2])
    error = _one_error(READERS[reader], path)
    assert error.path == str(path)
    assert str(path) in str(error)
    assert "not a readable ROS bag" in str(error)


@pytest.mark.parametrize("reader", ["read_samples", "read_sensor_messages", "read_pose_topic"])
def test_topic_not_in_bag_is_named_with_the_bags_topics(test_data: Path, reader: str) -> None:
    path = test_data / "robot_localization" / "test2.bag"
    read: dict[str, Callable[[], object]] = {
        "read_samples": lambda: list(read_samples(path, ["/gps/fix"])),
        "read_sensor_messages": lambda: list(read_sensor_messages(path, ["/gps/fix"])),
        "read_pose_topic": lambda: read_pose_topic(path, "/gps/fix"),
    }
    with pytest.raises(InputError) as excinfo:
        read[reader]()
    error = excinfo.value
    assert (error.path, error.field) == (str(path), "/gps/fix")
    assert "topic not in bag; its topics are: /imu/data (sensor_msgs/msg/Imu), " in str(error)


def test_topic_of_another_type_is_named(test_data: Path) -> None:
    path = test_data / "robot_localization" / "test2.bag"
    with pytest.raises(InputError, match="unsupported message type sensor_msgs/msg/Imu") as info:
        read_pose_topic(path, "/imu/data")
    assert (info.value.path, info.value.field) == (str(path), "/imu/data")


def _bag_of_unknown_type(path: Path) -> Path:
    """A rosbag2 (sqlite3) of ``my_msgs/msg/Thing`` whose definitions were removed."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg("float64 x\n", "my_msgs/msg/Thing"))
    with Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        connection = writer.add_connection("/thing", "my_msgs/msg/Thing", typestore=store)
        message = store.types["my_msgs/msg/Thing"](x=1.0)
        writer.write(connection, 1, store.serialize_cdr(message, "my_msgs/msg/Thing"))
    with sqlite3.connect(path / f"{path.name}.db3") as db:
        db.execute("DELETE FROM message_definitions")
    db.close()
    return path


def test_unknown_message_type_is_named(tmp_path: Path) -> None:
    path = _bag_of_unknown_type(tmp_path / "unknown")
    assert list_topics(path) == {"/thing": "my_msgs/msg/Thing"}
    assert list(read_samples(path)) == []  # every topic: only the types vinenav converts
    with pytest.raises(InputError, match="unsupported message type my_msgs/msg/Thing") as info:
        list(read_samples(path, ["/thing"]))
    assert (info.value.path, info.value.field) == (str(path), "/thing")
    with pytest.raises(InputError) as info:  # asked for, but no definition to decode it
        list(read_samples(path, ["/thing"], msgtypes=["my_msgs/msg/Thing"]))
    assert (info.value.path, info.value.field) == (str(path), "/thing")
    assert "not a readable ROS bag at message 0 (0-based) of the topic" in str(info.value)


def test_of_several_bags_the_bad_one_is_named(test_data: Path, tmp_path: Path) -> None:
    good = tmp_path / "good.bag"
    shutil.copy(test_data / "robot_localization" / "test2.bag", good)
    bad = tmp_path / "bad.bag"
    bad.write_bytes(good.read_bytes()[:5000])
    for read in (list_topics, lambda paths: list(read_samples(paths, [ODOM]))):
        assert _one_error(read, [good, bad]).path == str(bad)
        assert _one_error(read, [good, tmp_path / "gone.bag"]).path == str(tmp_path / "gone.bag")
    with pytest.raises(InputError, match="no bag given"):
        list_topics([])


def test_a_bag_that_does_not_open_says_how_to_reindex_it(test_data: Path, tmp_path: Path) -> None:
    """A cut-short ROS 1 bag (its index lost) names ``rosbag reindex``; a rosbag2 recording
    whose storage is damaged, ``ros2 bag reindex``; the message stays one line."""
    ros1 = tmp_path / "trunc.bag"
    ros1.write_bytes((test_data / "robot_localization" / "test2.bag").read_bytes()[:300_000])
    error = _one_error(list_topics, ros1)
    assert "Bag index looks damaged" in str(error)
    assert f"`rosbag reindex {ros1}` may rebuild its index" in str(error)
    ros2 = _bag_of_unknown_type(tmp_path / "ros2")
    (ros2 / "ros2.db3").write_bytes(b"not sqlite at all" * 64)
    error = _one_error(list_topics, ros2)
    assert f"`ros2 bag reindex {ros2}` may rebuild its index" in str(error)
    assert "\n" not in str(error)
