"""Pose topics as trajectories (vinenav.io.rosbag.poses) and the bag errors, on ROS 1 and ROS 2
(sqlite3, mcap) bags written here with rosbags."""

from __future__ import annotations

import logging
import shutil
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore
from scipy.spatial.transform import Rotation

from vinenav.errors import InputError
from vinenav.io.rosbag.poses import POSE_MSGTYPES, read_pose_topic
from vinenav.io.rosbag.read import list_topics
from vinenav.io.trajectories import detect_format, read_trajectory

KINDS = ["ros1", "ros2-sqlite3", "ros2-mcap"]
ODOMETRY = "nav_msgs/msg/Odometry"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POSE_COV = "geometry_msgs/msg/PoseWithCovarianceStamped"
IMU = "sensor_msgs/msg/Imu"


@dataclass(frozen=True)
class Topic:
    """One topic to record: message type, header stamps (ns), poses (x y z qx qy qz qw)."""

    msgtype: str
    stamps_ns: list[int]
    poses: np.ndarray
    frame_id: str = "map"


def typestore_for(kind: str) -> Typestore:
    return get_typestore(Stores.ROS1_NOETIC if kind == "ros1" else Stores.ROS2_HUMBLE)


def make_message(store: Typestore, kind: str, msgtype: str, stamp_ns: int, pose: Any, frame: str):
    t = store.types
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    stamp = t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
    header = (
        t["std_msgs/msg/Header"](seq=7, stamp=stamp, frame_id=frame)
        if kind == "ros1"
        else t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)
    )
    x, y, z, qx, qy, qz, qw = (float(v) for v in pose)
    ros_pose = t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=x, y=y, z=z),
        orientation=t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
    )
    with_cov = t["geometry_msgs/msg/PoseWithCovariance"](pose=ros_pose, covariance=np.zeros(36))
    if msgtype == POSE_STAMPED:
        return t[msgtype](header=header, pose=ros_pose)
    if msgtype == POSE_COV:
        return t[msgtype](header=header, pose=with_cov)
    zero = t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    twist = t["geometry_msgs/msg/TwistWithCovariance"](
        twist=t["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=np.zeros(36)
    )
    return t[msgtype](header=header, child_frame_id="base_link", pose=with_cov, twist=twist)


def imu_message(store: Typestore, kind: str, stamp_ns: int):
    t = store.types
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    stamp = t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
    extra = {"seq": 0} if kind == "ros1" else {}
    zero = t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    return t[IMU](
        header=t["std_msgs/msg/Header"](stamp=stamp, frame_id="imu", **extra),
        orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=np.zeros(9),
        angular_velocity=zero,
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=zero,
        linear_acceleration_covariance=np.zeros(9),
    )


def open_writer(base: Path, kind: str) -> tuple[Path, Any]:
    """A rosbags writer (not yet opened) for a bag of ``kind`` at ``base`` (``.bag`` for ROS 1)."""
    if kind == "ros1":
        path = base.with_name(base.name + ".bag")
        return path, Writer1(path)
    plugin = StoragePlugin.SQLITE3 if kind == "ros2-sqlite3" else StoragePlugin.MCAP
    return base, Writer2(base, version=9, storage_plugin=plugin)


def write_bag(base: Path, kind: str, topics: dict[str, Topic], imu_topic: str = "") -> Path:
    """A bag with ``topics`` (log time = message order) and, if named, an empty IMU topic."""
    store = typestore_for(kind)
    path, writer = open_writer(base, kind)
    serialize = store.serialize_ros1 if kind == "ros1" else store.serialize_cdr
    with writer:
        log_ns = 1_000_000_000
        for name, topic in topics.items():
            connection = writer.add_connection(name, topic.msgtype, typestore=store)
            for stamp_ns, pose in zip(topic.stamps_ns, topic.poses, strict=True):
                message = make_message(store, kind, topic.msgtype, stamp_ns, pose, topic.frame_id)
                writer.write(connection, log_ns, serialize(message, topic.msgtype))
                log_ns += 1_000
        if imu_topic:
            connection = writer.add_connection(imu_topic, IMU, typestore=store)
            writer.write(connection, log_ns, serialize(imu_message(store, kind, log_ns), IMU))
    return path


def random_poses(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    quats = Rotation.random(n, random_state=seed).as_quat()
    return np.column_stack((rng.normal(scale=50.0, size=(n, 3)), quats))


def random_stamps_ns(n: int, seed: int = 0) -> list[int]:
    rng = np.random.default_rng(seed)
    steps = rng.integers(1_000_000, 50_000_000, size=n)
    return [int(v) for v in 1_700_000_000 * 1_000_000_000 + np.cumsum(steps)]


def assert_bag_error(excinfo: pytest.ExceptionInfo[InputError], path: Path, field: str | None):
    assert excinfo.value.path == str(path)
    assert excinfo.value.field == field
    assert str(path) in str(excinfo.value)
    if field is not None:
        assert f"field '{field}'" in str(excinfo.value)


@pytest.mark.parametrize("msgtype", POSE_MSGTYPES)
@pytest.mark.parametrize("kind", KINDS)
def test_round_trip_each_container_and_type(tmp_path: Path, kind: str, msgtype: str) -> None:
    stamps_ns = random_stamps_ns(50, seed=1)
    poses = random_poses(50, seed=2)
    topic = Topic(msgtype, stamps_ns, poses, frame_id="odom")
    path = write_bag(tmp_path / "run", kind, {"/robot/pose": topic}, imu_topic="/imu/data")
    traj = read_pose_topic(path, "/robot/pose")
    assert traj.name == "robot_pose"
    assert traj.frame_id == "odom"
    assert len(traj) == 50
    np.testing.assert_array_equal(traj.stamps_s, [ns / 10**9 for ns in stamps_ns])  # nearest
    np.testing.assert_array_equal(traj.positions_xyz, poses[:, :3])
    np.testing.assert_allclose(traj.quats_xyzw, poses[:, 3:], rtol=0, atol=4e-16)
    assert list_topics(path) == {"/imu/data": IMU, "/robot/pose": msgtype}
    assert detect_format(path) == "bag"
    same = read_trajectory(path, topic="/robot/pose", name="est")
    assert same.name == "est"
    np.testing.assert_array_equal(same.stamps_s, traj.stamps_s)


@pytest.mark.parametrize("kind", KINDS)
def test_sorted_by_header_stamp_and_duplicates_dropped(
    tmp_path: Path, kind: str, caplog: pytest.LogCaptureFixture
) -> None:
    s = 1_000_000_000
    stamps_ns = [3 * s, 1 * s, 2 * s + 5, 2 * s + 5, 5 * s, 3 * s]
    poses = np.zeros((6, 7))
    poses[:, 0] = np.arange(6)
    poses[:, 6] = 1.0
    path = write_bag(tmp_path / "b", kind, {"/odom": Topic(ODOMETRY, stamps_ns, poses)})
    with caplog.at_level(logging.WARNING, logger="vinenav.io.rosbag.poses"):
        traj = read_pose_topic(path, "/odom")
    np.testing.assert_array_equal(traj.stamps_s, [1.0, 2.000000005, 3.0, 5.0])
    np.testing.assert_array_equal(traj.positions_xyz[:, 0], [1, 2, 0, 4])  # first of each kept
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1
    assert "dropped 2 message(s)" in warnings[0].getMessage()
    assert "/odom" in warnings[0].getMessage()


def test_no_warning_without_duplicates(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    path = write_bag(
        tmp_path / "b", "ros1", {"/p": Topic(POSE_STAMPED, random_stamps_ns(5), random_poses(5))}
    )
    with caplog.at_level(logging.WARNING, logger="vinenav.io.rosbag.poses"):
        read_pose_topic(path, "/p")
    assert caplog.records == []


@pytest.mark.parametrize(("index", "value"), [(2, np.nan), (3, np.inf)], ids=["nan", "inf"])
@pytest.mark.parametrize("kind", KINDS)
def test_non_finite_pose_names_topic_and_message(
    tmp_path: Path, kind: str, index: int, value: float
) -> None:
    poses = random_poses(6)
    poses[index, 1] = value
    path = write_bag(tmp_path / "b", kind, {"/p": Topic(POSE_COV, random_stamps_ns(6), poses)})
    with pytest.raises(InputError) as excinfo:
        read_pose_topic(path, "/p")
    assert_bag_error(excinfo, path, "/p")
    assert f"message {index} (0-based, bag order)" in str(excinfo.value)
    assert "invalid pose" in str(excinfo.value)


def test_zero_quaternion_is_an_error(tmp_path: Path) -> None:
    poses = random_poses(4)
    poses[1, 3:] = 0.0
    path = write_bag(
        tmp_path / "b", "ros2-mcap", {"/p": Topic(ODOMETRY, random_stamps_ns(4), poses)}
    )
    with pytest.raises(InputError) as excinfo:
        read_pose_topic(path, "/p")
    assert_bag_error(excinfo, path, "/p")
    assert "message 1 " in str(excinfo.value)
    assert "non-zero quaternion" in str(excinfo.value)


@pytest.mark.parametrize("kind", KINDS)
def test_missing_topic_lists_topics(tmp_path: Path, kind: str) -> None:
    topics = {"/odom": Topic(ODOMETRY, random_stamps_ns(3), random_poses(3))}
    path = write_bag(tmp_path / "b", kind, topics, imu_topic="/imu")
    with pytest.raises(InputError) as excinfo:
        read_pose_topic(path, "/odometry/filtered")
    assert_bag_error(excinfo, path, "/odometry/filtered")
    assert "topic not in bag" in str(excinfo.value)
    assert f"/imu ({IMU}), /odom ({ODOMETRY})" in str(excinfo.value)


@pytest.mark.parametrize("kind", KINDS)
def test_unsupported_message_type(tmp_path: Path, kind: str) -> None:
    path = write_bag(tmp_path / "b", kind, {}, imu_topic="/imu")
    with pytest.raises(InputError) as excinfo:
        read_pose_topic(path, "/imu")
    assert_bag_error(excinfo, path, "/imu")
    assert f"unsupported message type {IMU}" in str(excinfo.value)
    for supported in POSE_MSGTYPES:
        assert supported in str(excinfo.value)


@pytest.mark.parametrize("kind", KINDS)
def test_topic_without_messages(tmp_path: Path, kind: str) -> None:
    path = write_bag(tmp_path / "b", kind, {"/empty": Topic(POSE_STAMPED, [], np.empty((0, 7)))})
    assert list_topics(path) == {"/empty": POSE_STAMPED}
    with pytest.raises(InputError) as excinfo:
        read_pose_topic(path, "/empty")
    assert_bag_error(excinfo, path, "/empty")
    assert "topic has no messages" in str(excinfo.value)


def test_ros2_bag_without_definitions_uses_default_types(tmp_path: Path) -> None:
    topic = Topic(ODOMETRY, random_stamps_ns(4), random_poses(4))
    path = write_bag(tmp_path / "humble", "ros2-sqlite3", {"/odom": topic})
    with sqlite3.connect(path / "humble.db3") as db:  # as recorded by ROS 2 Humble itself
        db.execute("DELETE FROM message_definitions")
    db.close()
    traj = read_pose_topic(path, "/odom")
    np.testing.assert_array_equal(traj.positions_xyz, topic.poses[:, :3])


def test_missing_path(tmp_path: Path) -> None:
    for path in [tmp_path / "none.bag", tmp_path / "none"]:
        with pytest.raises(InputError) as excinfo:
            read_pose_topic(path, "/odom")
        assert_bag_error(excinfo, path, None)
        assert "no such bag" in str(excinfo.value)
        with pytest.raises(InputError):
            list_topics(path)


def corrupt_cases(tmp_path: Path) -> list[Path]:
    """Damaged bags of every container, each expected to fail to open or to read."""
    rng = np.random.default_rng(11)
    topics = {"/odom": Topic(ODOMETRY, random_stamps_ns(400), random_poses(400))}
    ros1 = write_bag(tmp_path / "good", "ros1", topics)
    cases = []
    random_bag = tmp_path / "random.bag"
    random_bag.write_bytes(rng.bytes(4096))
    empty_bag = tmp_path / "empty.bag"
    empty_bag.write_bytes(b"")
    cases += [random_bag, empty_bag]
    for fraction in (0.05, 0.5, 0.95):
        truncated = tmp_path / f"truncated_{fraction}.bag"
        truncated.write_bytes(ros1.read_bytes()[: int(ros1.stat().st_size * fraction)])
        cases.append(truncated)
    for kind, storage in [("ros2-sqlite3", "db3"), ("ros2-mcap", "mcap")]:
        good = write_bag(tmp_path / kind, kind, topics)
        data = (good / f"{kind}.{storage}").read_bytes()
        for label, damaged in [
            ("truncated", data[: len(data) // 2]),
            ("random", rng.bytes(len(data))),
            ("empty", b""),
        ]:
            bag = tmp_path / f"{kind}-{label}"
            shutil.copytree(good, bag)
            (bag / f"{kind}.{storage}").write_bytes(damaged)
            cases.append(bag)
        bad_yaml = tmp_path / f"{kind}-yaml"
        shutil.copytree(good, bad_yaml)
        (bad_yaml / "metadata.yaml").write_text("rosbag2_bagfile_information: [1, 2\n")
        cases.append(bad_yaml)
    no_metadata = tmp_path / "not-a-bag"
    no_metadata.mkdir()
    text_file = tmp_path / "poses.txt"
    text_file.write_text("1 2 3 4 5 6 7 8\n")
    return [*cases, no_metadata, text_file]


def test_corrupt_bags_are_input_errors(tmp_path: Path) -> None:
    for path in corrupt_cases(tmp_path):
        with pytest.raises(InputError) as excinfo:
            read_pose_topic(path, "/odom")
        assert excinfo.value.path == str(path), path
        assert "not a readable ROS bag" in str(excinfo.value), str(excinfo.value)


def test_bag_needs_topic_in_read_trajectory(tmp_path: Path) -> None:
    topics = {
        "/odom": Topic(ODOMETRY, random_stamps_ns(3), random_poses(3)),
        "/pose": Topic(POSE_STAMPED, random_stamps_ns(3), random_poses(3)),
    }
    path = write_bag(tmp_path / "b", "ros2-mcap", topics, imu_topic="/imu")
    with pytest.raises(InputError) as excinfo:
        read_trajectory(path)
    assert_bag_error(excinfo, path, None)
    assert "needs a pose topic" in str(excinfo.value)
    assert "pose topics in this bag: /odom, /pose" in str(excinfo.value)


def test_real_ros1_bag(test_data: Path) -> None:
    path = test_data / "robot_localization" / "test2.bag"
    assert list_topics(path) == {
        "/imu/data": "sensor_msgs/msg/Imu",
        "/jackal_velocity_controller/odom": ODOMETRY,
    }
    traj = read_trajectory(path, topic="/jackal_velocity_controller/odom")
    assert traj.name == "jackal_velocity_controller_odom"
    assert traj.frame_id == "odom"
    assert len(traj) == 3060
    assert traj.stamps_s is not None
    assert np.all(np.diff(traj.stamps_s) > 0.0)
    assert traj.stamps_s[0] == 47.584
    assert traj.stamps_s[-1] == 108.764
    np.testing.assert_array_equal(
        traj.positions_xyz[0], [0.1571574254425733, -0.00041900730771831583, 0.0]
    )


def test_truncated_real_bag(test_data: Path, tmp_path: Path) -> None:
    data = (test_data / "robot_localization" / "test2.bag").read_bytes()
    path = tmp_path / "test2.bag"
    path.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(InputError) as excinfo:
        read_pose_topic(path, "/jackal_velocity_controller/odom")
    assert_bag_error(excinfo, path, None)
    assert "not a readable ROS bag" in str(excinfo.value)


@pytest.mark.parametrize("kind", KINDS)
def test_undecodable_message_is_input_error(tmp_path: Path, kind: str) -> None:
    store = typestore_for(kind)
    serialize = store.serialize_ros1 if kind == "ros1" else store.serialize_cdr
    good = make_message(store, kind, ODOMETRY, 10**9, random_poses(1)[0], "map")
    path, writer = open_writer(tmp_path / "b", kind)
    with writer:
        connection = writer.add_connection("/odom", ODOMETRY, typestore=store)
        writer.write(connection, 1, serialize(good, ODOMETRY))
        writer.write(connection, 2, b"\x00\x01\x00\x00short")
    with pytest.raises(InputError) as excinfo:
        read_pose_topic(path, "/odom")
    assert_bag_error(excinfo, path, "/odom")
    assert "not a readable ROS bag at message 1 (0-based) of the topic" in str(excinfo.value)
    assert "Could not deserialize" in str(excinfo.value)  # rosbags' own message


@pytest.mark.parametrize(("kind", "suffix"), [("ros2-sqlite3", "db3"), ("ros2-mcap", "mcap")])
def test_ros2_storage_file_alone(tmp_path: Path, kind: str, suffix: str) -> None:
    topic = Topic(POSE_STAMPED, random_stamps_ns(5), random_poses(5))
    storage = write_bag(tmp_path / "b", kind, {"/pose": topic}) / f"b.{suffix}"
    assert detect_format(storage) == "bag"
    traj = read_trajectory(storage, topic="/pose")
    np.testing.assert_array_equal(traj.positions_xyz, topic.poses[:, :3])
