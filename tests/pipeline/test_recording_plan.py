"""Roles by message type, the robot description, the plan, and the errors of an unusable bag."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vinenav.commands.experiment import parse_settings
from vinenav.errors import InputError
from vinenav.io.rosbag.write import BagWriter
from vinenav.pipeline.experiment_config import apply_settings, experiment_from_dict
from vinenav.pipeline.experiment_setup import resolve_setup, transform_lines
from vinenav.pipeline.recording_plan import RecordingPlan, check_frames, choose_roles
from vinenav.pipeline.robot_config import (
    CONFIGS_DIR,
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
    # The plan says which candidates were set aside, why, and how to take one anyway.
    assert roles["wheel_odom"].note == (
        "/odometry/filtered set aside: a filter's output, not wheel odometry (--set "
        "topics.wheel_odom=/odometry/filtered to use it); /odometry/gps set aside: GNSS "
        "odometry, not wheel odometry (--set topics.wheel_odom=/odometry/gps to use it)"
    )


def test_a_filter_output_beside_the_wheels_is_set_aside_in_the_plan():
    """test2.bag's wheel odometry beside what robot_localization published from it."""
    types = {"/jackal_velocity_controller/odom": ODOM, "/odometry/filtered": ODOM, "/imu/data": IMU}
    plan = RecordingPlan("r", Path("r.bag"), choose_roles(types, RobotDescription(), Path("r")))
    line = next(x for x in plan.lines() if x.lstrip().startswith("wheel_odom"))
    assert "/jackal_velocity_controller/odom" in line and "detected" in line
    assert "/odometry/filtered set aside: a filter's output, not wheel odometry" in line
    assert "--set topics.wheel_odom=/odometry/filtered to use it" in line
    # Alone, the filter's output is still no wheel odometry: the role is absent, and says why.
    alone = choose_roles({"/odometry/filtered": ODOM, "/imu/data": IMU}, RobotDescription(),
                         Path("r"))  # fmt: skip
    assert alone["wheel_odom"].topic is None and "set aside" in alone["wheel_odom"].note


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
    assert gnss.topic is None and gnss.source == "robot description"
    assert gnss.note == ("/nope, named by the robot description, is not in the recording; its "
                         "sensor_msgs/msg/NavSatFix topics: /gps/fix")  # fmt: skip


def test_a_topic_given_with_set_must_be_in_the_recording():
    robot = RobotDescription(topics=RobotTopics(imu="/imu/dta"))
    with pytest.raises(InputError) as info:
        choose_roles(SIM_TYPES, robot, Path("run"), set_roles={"imu"})
    assert info.value.field == "topics.imu" and info.value.path == "run"
    assert info.value.reason == ("/imu/dta (given with --set) is not in the recording; its "
                                 "sensor_msgs/msg/Imu topics: /imu/data")  # fmt: skip
    robot = RobotDescription(topics=RobotTopics(imu="/imu/data", gnss="/gps/fix"))
    roles = choose_roles(SIM_TYPES, robot, Path("run"), set_roles={"imu"})
    assert (roles["imu"].source, roles["gnss"].source) == ("--set", "robot description")
    assert roles["scan"].source == "detected"


def test_an_empty_set_topic_means_no_such_sensor():
    settings = parse_settings(["topics.ground_truth=", "topics.scan=  ", "topics.imu=null"])
    assert settings == {"topics.ground_truth": "", "topics.scan": "", "topics.imu": None}
    base = experiment_from_dict({"bag": "run", "robot": "husky_sim"})
    config = apply_settings(base, settings)
    setup = resolve_setup(config)
    assert setup.robot.topics.absent() == {"ground_truth", "scan"}
    assert setup.robot.topics.imu is None  # null: detected, the description's name dropped
    assert setup.set_roles == {"ground_truth", "scan"}
    roles = choose_roles(SIM_TYPES, setup.robot, Path("run"), setup.set_roles)
    assert roles["ground_truth"].topic is None and roles["ground_truth"].source == "--set"
    assert roles["ground_truth"].note == "none on this robot"
    assert (roles["imu"].topic, roles["imu"].source) == ("/imu/data", "detected")


def test_the_plan_shows_the_transform_used_and_what_it_overrode():
    q = np.array([0.0, 0.0, 0.0, 1.0])
    recorded = StaticTransform("base_link", "gps_link", np.array([0.0, 0.0, 0.75]), q)
    laser = StaticTransform("base_link", "laser", np.array([0.35, 0.0, 0.3]), q)
    described = StaticTransform("base_link", "gps_link", np.array([-0.2, 0.0, 0.6]), q)
    given = StaticTransform("gps_link", "base_link", np.array([0.1, 0.0, -0.5]), q)
    lines = transform_lines([(recorded, "/tf_static"), (laser, "/tf_static"),
                             (described, "robot description")])  # fmt: skip
    assert lines == [
        "base_link -> gps_link (-0.200, 0.000, 0.600) m, robot description (overrides "
        "/tf_static's (0.000, 0.000, 0.750) m)",
        "base_link -> laser (0.350, 0.000, 0.300) m, /tf_static",
    ]
    # The same pair written the other way round is the same edge of the tree.
    lines = transform_lines([(recorded, "/tf_static"), (described, "robot description"),
                             (given, "--static-tf")])  # fmt: skip
    assert lines == [
        "gps_link -> base_link (0.100, 0.000, -0.500) m, --static-tf (overrides /tf_static's "
        "(0.000, 0.000, 0.750) m; robot description's (-0.200, 0.000, 0.600) m)"
    ]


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
        robot = load_robot(path)  # every file in robots/ is a description
        for file in [*robot.filters.values(), robot.gnss.params, robot.wheel_params]:
            assert file is None or file.is_file(), (path.name, file)
    with pytest.raises(InputError) as info:
        load_robot(Path("jackal_ekf_local"))  # a filter YAML, not a robot
    assert "(shipped: husky_gnss_template, husky_sim, jackal_test2)" in str(info.value)


def test_a_copied_template_names_shipped_configs_by_their_bare_names(tmp_path: Path):
    copy = tmp_path / "mine" / "my_husky.yaml"
    copy.parent.mkdir()
    copy.write_text((ROBOTS_DIR / "husky_gnss_template.yaml").read_text(encoding="utf-8"))
    robot = load_robot(copy)
    assert robot.gnss.params == CONFIGS_DIR / "navsat_global.yaml"
    jackal = load_robot(Path("jackal_test2"))
    assert jackal.filters == {"ekf_local": CONFIGS_DIR / "jackal_ekf_local.yaml",
                              "ekf_global": CONFIGS_DIR / "ekf_global.yaml"}  # fmt: skip
    # A file of that bare name beside the description is the description's own.
    (copy.parent / "navsat_global").write_text("navsat_transform: {}\n", encoding="utf-8")
    assert load_robot(copy).gnss.params == copy.parent / "navsat_global"


@pytest.mark.parametrize(
    ("text", "field", "missing"),
    [
        ("gnss: {params: ../navsat_global.yaml}\n", "gnss.params", "navsat_global.yaml"),
        ("wheel_params: wheel.yaml\n", "wheel_params", "mine/wheel.yaml"),
        ("landmarks: /nowhere/reflectors.csv\n", "landmarks", "/nowhere/reflectors.csv"),
        ("filters: {ekf_local: ekf_locl}\n", "filters.ekf_local", "mine/ekf_locl"),
    ],
)
def test_every_file_a_description_names_is_checked_when_loaded(
    tmp_path: Path, text: str, field: str, missing: str
):
    path = tmp_path / "mine" / "robot.yaml"
    path.parent.mkdir()
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as info:
        load_robot(path)
    assert info.value.path == str(path) and info.value.field == field
    assert info.value.reason.startswith(f"no such file {tmp_path / missing}")
    assert "\n" not in str(info.value)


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
    # --set names one: the plan is printed (the topic's source: --set) and the run goes on;
    # a simulation setting is said to be unused on a recording.
    done = _experiment(bag, tmp_path / "out", "--set", "topics.imu=/imu/left",
                       "--set", "duration_s=5")  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert re.search(r"imu +/imu/left +--set ", done.stdout)
    assert "reference: none" in done.stdout
    assert ("note: duration_s=5.0: simulation settings, not used on a recording (the whole "
            "recording is used as it was recorded)") in done.stdout  # fmt: skip


def _one_line_error(done: subprocess.CompletedProcess[str], out: Path) -> str:
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert "stages:" not in done.stdout and not out.exists()  # before any stage ran
    return lines[0]


def test_cli_inputs_that_cannot_apply_exit_2_before_any_stage(tmp_path: Path):
    bag = tmp_path / "imu"
    with BagWriter(bag) as writer:
        for stamp in (1.0, 2.0):
            writer.write("/imu/data", _imu(stamp))
    out = tmp_path / "out"
    # A copy of an older template naming ../navsat_global.yaml: the description, field, path.
    robot = tmp_path / "x" / "my_husky.yaml"
    robot.parent.mkdir()
    robot.write_text("gnss: {params: ../navsat_global.yaml}\n", encoding="utf-8")
    line = _one_line_error(_experiment(bag, out, "--robot", str(robot)), out)
    assert line.startswith(f"vinenav: error: {robot}: field 'gnss.params': no such file "
                           f"{tmp_path / 'navsat_global.yaml'}")  # fmt: skip
    # A --set topic the recording lacks: the role, the topic, what the recording has.
    line = _one_line_error(_experiment(bag, out, "--set", "topics.imu=/imu/dta"), out)
    assert line.endswith("field 'topics.imu': /imu/dta (given with --set) is not in the "
                         "recording; its sensor_msgs/msg/Imu topics: /imu/data")  # fmt: skip
    # --seed shapes a simulation only.
    line = _one_line_error(_experiment(bag, out, "--seed", "3"), out)
    assert "field '--seed'" in line and "a recording (--bag) has none" in line
    # A reference on another clock: the file and both time ranges.
    far = tmp_path / "far.tum"
    far.write_text("1000.0 0 0 0 0 0 0 1\n1001.0 1 0 0 0 0 0 1\n", encoding="utf-8")
    line = _one_line_error(_experiment(bag, out, "--reference", str(far)), out)
    assert line.endswith(f"{far}: field 'reference': its stamps 1000.000–1001.000 s do not "
                         "overlap the recording's 1.000–2.000 s "
                         f"({bag}): a reference must share the recording's clock")  # fmt: skip
    # One on its clock is accepted and named after its file.
    near = tmp_path / "mocap_run.tum"
    near.write_text("1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n", encoding="utf-8")
    done = _experiment(bag, out, "--reference", str(near))
    assert done.returncode == 0, done.stderr
    assert "reference: file (mocap_run)" in done.stdout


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
    assert "give it with --static-tf base_link imu_link X Y Z YAW PITCH ROLL" in done.stderr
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
    line = "base_link -> imu_link (0.000, 0.000, 0.100) m, --static-tf"
    assert line in done.stdout
    done = _experiment(bag, tmp_path / "out2", "--static-tf", "base_link", "imu_link", "0")
    assert done.returncode == 2 and "--static-tf needs PARENT CHILD" in done.stderr
    done = _experiment(bag, tmp_path / "out2", "--no-such-option")
    assert done.returncode == 2 and "no such option '--no-such-option'" in done.stderr
