"""Roles by message type, the robot description, the plan, and the errors of an unusable bag."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vinenav.errors import InputError
from vinenav.io.rosbag.write import BagWriter
from vinenav.pipeline.recording_plan import RecordingPlan, check_frames, choose_roles
from vinenav.pipeline.robot_config import (
    ROBOTS_DIR,
    RobotDescription,
    RobotTopics,
    load_robot,
    robot_from_dict,
)
from vinenav.recording import normalise_frame
from vinenav.types import ImuSample, PoseSample, StaticTransform

VINENAV = str(Path(sys.executable).parent / "vinenav")
IMU = "sensor_msgs/msg/Imu"
ODOM = "nav_msgs/msg/Odometry"
SIM_TYPES = {
    "/wheel/joint_states": "sensor_msgs/msg/JointState",
    "/imu/data": IMU,
    "/gps/fix": "sensor_msgs/msg/NavSatFix",
    "/scan": "sensor_msgs/msg/LaserScan",
    "/camera/color/image_raw": "sensor_msgs/msg/Image",
    "/camera/aligned_depth_to_color/image_raw": "sensor_msgs/msg/Image",
    "/camera/color/camera_info": "sensor_msgs/msg/CameraInfo",
    "/camera/aligned_depth_to_color/camera_info": "sensor_msgs/msg/CameraInfo",
    "/ground_truth/odom": ODOM,
    "/tf_static": "tf2_msgs/msg/TFMessage",
}


def _imu(stamp: float, frame: str = "base_link") -> ImuSample:
    return ImuSample(stamp, frame, np.array([0, 0, 0, 1.0]), np.eye(3) * 1e-4, np.zeros(3),
                     np.eye(3) * 1e-4, np.array([0, 0, 9.81]), np.eye(3))  # fmt: skip


def test_the_simulators_topics_are_detected_by_type_and_name():
    roles = choose_roles(SIM_TYPES, RobotDescription(), Path("run"))
    topics = {role: choice.topic for role, choice in roles.items()}
    assert topics == {
        "wheel_odom": None,  # the only Odometry is the truth
        "joint_states": "/wheel/joint_states",
        "imu": "/imu/data",
        "gnss": "/gps/fix",
        "rgb": "/camera/color/image_raw",
        "depth": "/camera/aligned_depth_to_color/image_raw",
        "camera_info": "/camera/color/camera_info",  # beside the colour image
        "scan": "/scan",
        "ground_truth": "/ground_truth/odom",
    }
    assert {c.source for c in roles.values() if c.topic} == {"detected"}


def test_the_shipped_husky_names_exactly_what_is_detected():
    robot = load_robot(Path("husky_sim"))
    described = choose_roles(SIM_TYPES, robot, Path("run"))
    detected = choose_roles(SIM_TYPES, RobotDescription(), Path("run"))
    assert {r: c.topic for r, c in described.items()} == {r: c.topic for r, c in detected.items()}
    assert {c.source for c in described.values() if c.topic} == {"robot description"}
    assert set(robot.filters) == {"ekf_gps", "ekf_vo", "ekf_fused"}
    assert all(path.is_file() for path in robot.filters.values())


def test_two_imus_stop_and_name_both():
    types = {"/imu/left": IMU, "/imu/right": IMU, "/odom": ODOM}
    with pytest.raises(InputError) as info:
        choose_roles(types, RobotDescription(), Path("r.bag"))
    message = str(info.value)
    assert "/imu/left" in message and "/imu/right" in message
    assert info.value.field == "topics.imu"
    assert "--set topics.imu=" in message
    # Naming one in the description (or --set) settles it.
    robot = RobotDescription(topics=RobotTopics(imu="/imu/right"))
    assert choose_roles(types, robot, Path("r.bag"))["imu"].topic == "/imu/right"


def test_wheel_odometry_is_told_from_filter_and_gnss_outputs():
    types = {"/odometry/filtered": ODOM, "/odometry/gps": ODOM, "/mocap/ground_truth": ODOM,
             "/husky_velocity_controller/odom": ODOM, "/imu/data": IMU}  # fmt: skip
    roles = choose_roles(types, RobotDescription(), Path("r.bag"))
    assert roles["wheel_odom"].topic == "/husky_velocity_controller/odom"
    assert roles["ground_truth"].topic == "/mocap/ground_truth"


def test_no_usable_topic_names_what_is_there():
    types = {"/chatter": "std_msgs/msg/String", "/pose": "geometry_msgs/msg/PoseStamped"}
    with pytest.raises(InputError, match="no usable topic") as info:
        choose_roles(types, RobotDescription(), Path("r.bag"))
    assert "/chatter (std_msgs/msg/String)" in str(info.value)
    assert "sensor_msgs/msg/Imu" in str(info.value)


def test_a_described_topic_of_the_wrong_type_is_refused_and_a_missing_one_noted():
    robot = RobotDescription(topics=RobotTopics(imu="/gps/fix", gnss="/nope"))
    with pytest.raises(InputError, match="needs sensor_msgs/msg/Imu") as info:
        choose_roles(SIM_TYPES, robot, Path("run"))
    assert info.value.field == "topics.imu"
    robot = RobotDescription(topics=RobotTopics(gnss="/nope"))
    gnss = choose_roles(SIM_TYPES, robot, Path("run"))["gnss"]
    assert gnss.topic is None and gnss.note == "/nope is not in the recording"


def test_frames_with_a_leading_slash_are_the_same_frame():
    assert normalise_frame("/gps") == "gps" and normalise_frame("gps") == "gps"
    robot = robot_from_dict(
        {
            "static_transforms": [["/base_link", "/gps", 0.1, 0.0, 0.5, 0.0, 0.0, 0.0]],
            "identity_frames": ["/imu"],
        }
    )
    frames = [(t.parent_frame, t.child_frame) for t in robot.transforms()]
    assert frames == [("base_link", "gps"), ("base_link", "imu")]
    plan = RecordingPlan("r", Path("r.bag"), choose_roles(SIM_TYPES, RobotDescription(), Path("r")))
    check_frames(plan, {"gnss": "/gps", "imu": "imu"}, robot.transforms(), "base_link")
    assert plan.frames == {"gnss": "gps", "imu": "imu"}


def test_a_sensor_frame_without_a_transform_is_an_error_unless_declared():
    plan = RecordingPlan("r", Path("r.bag"), choose_roles(SIM_TYPES, RobotDescription(), Path("r")))
    known = [StaticTransform("base_link", "laser", np.zeros(3), np.array([0, 0, 0, 1.0]))]
    with pytest.raises(InputError, match=r"imu frame 'imu_rot'.*identity_frames") as info:
        check_frames(plan, {"imu": "/imu_rot", "scan": "laser"}, known, "base_link")
    assert info.value.field == "static_transforms"
    check_frames(plan, {"imu": "base_link", "scan": "laser"}, known, "base_link")


def test_shipped_descriptions_are_valid_and_their_files_exist():
    for path in sorted(ROBOTS_DIR.glob("*.yaml")):
        if path.stem.endswith(("_local", "_global")):
            continue  # filter parameter files beside the descriptions
        robot = load_robot(path)
        for file in [*robot.filters.values(), robot.gnss.params, robot.wheel_params]:
            assert file is None or file.is_file(), (path.name, file)


def test_bad_descriptions_name_the_field(tmp_path: Path):
    path = tmp_path / "robot.yaml"
    path.write_text("name: r\ntopics: {imu: /imu, lidar: /scan}\n", encoding="utf-8")
    with pytest.raises(InputError, match="lidar") as info:
        load_robot(path)
    assert info.value.path == str(path)
    path.write_text("static_transforms: [[base_link, imu, 0, 0, .nan, 0, 0, 0]]\n")
    with pytest.raises(InputError, match="finite"):
        load_robot(path)
    with pytest.raises(InputError, match=r"shipped: .*husky_sim"):
        load_robot(Path("no_such_robot"))


def _bag(path: Path, topics: dict[str, object]) -> Path:
    with BagWriter(path) as writer:
        for topic, sample in topics.items():
            writer.write(topic, sample)
    return path


def _experiment(bag: Path, out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    cmd = [VINENAV, "experiment", "--bag", str(bag), "--out", str(out), *extra]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)


def test_cli_two_imus_exit_2_naming_both(tmp_path: Path):
    bag = _bag(tmp_path / "two_imus", {"/imu/left": _imu(1.0), "/imu/right": _imu(1.0)})
    done = _experiment(bag, tmp_path / "out")
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert "/imu/left" in lines[0] and "/imu/right" in lines[0] and str(bag) in lines[0]
    assert not (tmp_path / "out").exists()
    # --set names one: the plan is printed and the run goes on.
    done = _experiment(bag, tmp_path / "out", "--set", "topics.imu=/imu/left")
    assert done.returncode == 0, done.stderr
    assert "imu           /imu/left" in done.stdout
    assert "reference: none" in done.stdout


def test_cli_no_usable_topic_exit_2(tmp_path: Path):
    pose = PoseSample(1.0, "map", np.zeros(3), np.array([0, 0, 0, 1.0]), np.eye(6))
    bag = _bag(tmp_path / "poses", {"/pose": pose})
    done = _experiment(bag, tmp_path / "out")
    assert done.returncode == 2
    assert "no usable topic" in done.stderr and "/pose" in done.stderr
    assert not (tmp_path / "out").exists()


def test_cli_static_tf_places_a_sensor_frame(tmp_path: Path):
    bag = _bag(tmp_path / "imu_link", {"/imu/data": _imu(1.0, "/imu_link")})
    done = _experiment(bag, tmp_path / "out")
    assert done.returncode == 2 and "imu frame 'imu_link'" in done.stderr
    done = _experiment(
        bag,
        tmp_path / "out",
        "--static-tf",
        "base_link",
        "imu_link",
        "0",
        "0",
        "0.1",
        "0",
        "0",
        "0",
    )
    assert done.returncode == 0, done.stderr
    line = "base_link -> imu_link (0.000, 0.000, 0.100) m, robot description or --static-tf"
    assert line in done.stdout
    done = _experiment(bag, tmp_path / "out2", "--static-tf", "base_link", "imu_link", "0")
    assert done.returncode == 2 and "--static-tf needs PARENT CHILD" in done.stderr
    done = _experiment(bag, tmp_path / "out2", "--no-such-option")
    assert done.returncode == 2 and "no such option '--no-such-option'" in done.stderr
