"""Sensor messages from ROS 1 / ROS 2 bags, /tf_static, and filtered odometry written back."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from vinenav.errors import InputError
from vinenav.io.rosbag.read import read_sensor_messages, read_static_transforms
from vinenav.types import ImuSample, OdometrySample, PoseSample, TwistSample

STORE = get_typestore(Stores.ROS2_HUMBLE)
T = STORE.types


def header(t, frame):
    sec, nsec = divmod(round(t * 1e9), 10**9)
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame
    )


def vec(x, y, z):
    return T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)


def quat():
    return T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)


def pose(x):
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=0.0, z=0.0), orientation=quat()
    )


def twist(v):
    return T["geometry_msgs/msg/Twist"](linear=vec(v, 0.0, 0.0), angular=vec(0.0, 0.0, 0.1))


def cov(n, v):
    return (np.eye(n) * v).ravel()


def write_bag(path):
    msgs = {
        "/imu/data": (
            "sensor_msgs/msg/Imu",
            lambda t: T["sensor_msgs/msg/Imu"](
                header=header(t, "imu_link"),
                orientation=quat(),
                orientation_covariance=cov(3, 0.01),
                angular_velocity=vec(0.0, 0.0, 0.2),
                angular_velocity_covariance=cov(3, 0.02),
                linear_acceleration=vec(0.0, 0.0, 9.8),
                linear_acceleration_covariance=cov(3, 0.03),
            ),
        ),
        "/odometry/wheel": (
            "nav_msgs/msg/Odometry",
            lambda t: T["nav_msgs/msg/Odometry"](
                header=header(t, "odom"),
                child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=pose(t), covariance=cov(6, 0.1)
                ),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=twist(1.0), covariance=cov(6, 0.2)
                ),
            ),
        ),
        "/pose": (
            "geometry_msgs/msg/PoseWithCovarianceStamped",
            lambda t: T["geometry_msgs/msg/PoseWithCovarianceStamped"](
                header=header(t, "map"),
                pose=T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=pose(2 * t), covariance=cov(6, 0.3)
                ),
            ),
        ),
        "/twist": (
            "geometry_msgs/msg/TwistWithCovarianceStamped",
            lambda t: T["geometry_msgs/msg/TwistWithCovarianceStamped"](
                header=header(t, "base_link"),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=twist(0.5), covariance=cov(6, 0.4)
                ),
            ),
        ),
    }
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        tf_conn = writer.add_connection("/tf_static", "tf2_msgs/msg/TFMessage", typestore=STORE)
        tf = T["geometry_msgs/msg/TransformStamped"](
            header=header(0.5, "base_link"),
            child_frame_id="imu_link",
            transform=T["geometry_msgs/msg/Transform"](
                translation=vec(0.1, 0.0, 0.2), rotation=quat()
            ),
        )
        writer.write(
            tf_conn,
            500_000_000,
            STORE.serialize_cdr(
                T["tf2_msgs/msg/TFMessage"](transforms=[tf]), "tf2_msgs/msg/TFMessage"
            ),
        )
        conns = {
            topic: writer.add_connection(topic, kind, typestore=STORE)
            for topic, (kind, _) in msgs.items()
        }
        for k in range(5):
            for j, (topic, (kind, make)) in enumerate(msgs.items()):
                t = 1.0 + 0.1 * k + 0.01 * j
                writer.write(conns[topic], round(t * 1e9), STORE.serialize_cdr(make(t), kind))


def test_ros2_bag_messages_in_time_order_across_topics(tmp_path):
    bag = tmp_path / "in"
    write_bag(bag)
    msgs = list(read_sensor_messages([bag], ["/imu/data", "/odometry/wheel", "/pose", "/twist"]))
    assert len(msgs) == 20
    receive = [m.receive_s for m in msgs]
    assert receive == sorted(receive)
    kinds = {m.topic: type(m.sample) for m in msgs}
    assert kinds == {
        "/imu/data": ImuSample,
        "/odometry/wheel": OdometrySample,
        "/pose": PoseSample,
        "/twist": TwistSample,
    }
    odom = next(m.sample for m in msgs if m.topic == "/odometry/wheel")
    assert odom.stamp_s == pytest.approx(1.01) and odom.child_frame_id == "base_link"
    np.testing.assert_allclose(np.diag(odom.twist_cov), [0.2] * 6)
    imu = msgs[0].sample
    assert imu.frame_id == "imu_link" and imu.linear_acceleration[2] == pytest.approx(9.8)
    (tf,) = read_static_transforms([bag])
    assert (tf.parent_frame, tf.child_frame) == ("base_link", "imu_link")
    np.testing.assert_allclose(tf.translation_xyz, [0.1, 0.0, 0.2])


def test_missing_topic_is_named(tmp_path):
    bag = tmp_path / "in"
    write_bag(bag)
    with pytest.raises(InputError) as err:
        list(read_sensor_messages([bag], ["/odometry/gps"]))
    assert err.value.field == "/odometry/gps"
    assert list(read_sensor_messages([bag], ["/odometry/gps"], allow_missing=True)) == []
    with pytest.raises(InputError, match="no such bag"):
        list(read_sensor_messages([tmp_path / "absent"], ["/x"]))


def test_ros1_bag(test_data):
    bag = test_data / "robot_localization" / "test2.bag"
    msgs = list(read_sensor_messages([bag], ["/imu/data", "/jackal_velocity_controller/odom"]))
    assert len(msgs) == 6121
    assert read_static_transforms([bag]) == []
