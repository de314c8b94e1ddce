"""Bring your own robot: the experiment on recordings that are not the simulator's own.

- test2.bag (robot_localization's real Jackal recording) with the shipped Jackal description;
- a simulated run re-recorded as a foreign robot (other topic names, frame ids with a leading
  '/', no /tf_static, the IMU mounted rotated, wheel odometry as nav_msgs/Odometry), which must
  give the native run's trajectories;
- a user's filter in an experiment YAML gets the description's transforms (a rotated IMU).
"""

from __future__ import annotations

import json
import math
import re
import shutil
from html import unescape
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from vinenav.io.rosbag.read import read_bag_metadata, read_samples, read_static_transforms
from vinenav.io.rosbag.write import BagWriter
from vinenav.io.trajectories import read_tum
from vinenav.pipeline.experiment import ExperimentRequest, run_experiment
from vinenav.pipeline.experiment_config import CONFIGS_DIR, experiment_from_dict
from vinenav.pipeline.experiment_setup import constant_transforms
from vinenav.pipeline.frontends import WheelOdomRequest, run_wheel_odometry
from vinenav.pipeline.fuse import FuseRequest, run_fuse
from vinenav.pipeline.simulate import SimulateRequest, run_simulate
from vinenav.recording import DATUM_KEYS, SIM_TOPICS
from vinenav.sim.presets import preset
from vinenav.types import ImuSample, NavSatFixSample, OdometrySample, StaticTransform

FOREIGN = {"wheel_odom": "/husky_velocity_controller/odom", "imu": "/imu/raw",
           "gnss": "/navsat/fix", "ground_truth": "/mocap/ground_truth"}  # fmt: skip
R_X90 = Rotation.from_euler("x", 90.0, degrees=True)


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("own_robot_cache")


def _tum(folder: Path, name: str) -> np.ndarray:
    traj = read_tum(folder / f"{name}.tum")
    assert traj.stamps_s is not None
    return np.column_stack([traj.stamps_s, traj.positions_xyz, traj.quats_xyzw])


# --- test2.bag, the Jackal -------------------------------------------------------------------


def test_jackal_recording_with_its_description(test_data: Path, cache_dir: Path, tmp_path: Path):
    bag = test_data / "robot_localization" / "test2.bag"
    config = experiment_from_dict({"name": "jackal", "bag": str(bag), "robot": "jackal_test2"})
    plans = []
    outcome = run_experiment(
        ExperimentRequest(config=config, out_dir=tmp_path / "report", cache_dir=cache_dir),
        on_plan=plans.append,
    )
    plan = plans[0]
    text = "\n".join(plan.lines())
    assert "/jackal_velocity_controller/odom" in text and "/imu/data" in text
    assert plan.topic("wheel_odom") == "/jackal_velocity_controller/odom"
    assert plan.topic("imu") == "/imu/data"
    assert {plan.roles[r].source for r in ("wheel_odom", "imu")} == {"robot description"}
    assert not plan.planned("ekf_global").runs  # no GNSS: skipped, with the reason
    assert plan.planned("ekf_global").reason == (
        "missing input /odometry/gps, the output of the gnss stage, which is skipped"
    )
    assert plan.planned("gnss").reason == "no sensor_msgs/NavSatFix in the recording"
    # ekf_local is `vinenav fuse` with the same parameters (the Jackal's topic names).
    params = tmp_path / "ekf_local.yaml"
    text = (CONFIGS_DIR / "jackal_ekf_local.yaml").read_text(encoding="utf-8")
    text = text.replace("/odometry/wheel", "/jackal_velocity_controller/odom")
    params.write_text(text, encoding="utf-8")
    run_fuse(FuseRequest(bag_paths=[bag], params_path=params, tum_path=tmp_path / "fuse.tum"))
    ours = _tum(tmp_path / "report", "ekf_local")
    fused = _tum(tmp_path, "fuse")
    assert ours.shape == fused.shape and ours.shape[0] > 2000
    assert np.max(np.abs(ours - fused)) <= 1e-9
    # robot_localization's own bound for this bag (its test YAML): the final position.
    final = ours[-1, 1:4]
    assert np.linalg.norm(final - [1.0206, 3.4292, 0.7419]) <= 0.1383
    # The report says there is no ground truth.
    summary = json.loads((tmp_path / "report" / "summary.json").read_text())
    assert summary["reference"] == outcome.result.reference == "none"
    assert summary["plan"]["roles"]["wheel_odom"]["topic"] == "/jackal_velocity_controller/odom"
    page = (tmp_path / "report" / "index.html").read_text(encoding="utf-8")
    assert 'id="reference-banner" data-reference="none"' in page
    assert "No ground truth." in page
    assert "nothing in this report measures accuracy" in page
    # The wheel estimate is compared with ekf_local: a difference, labelled as one.
    assert outcome.result.references() == ["ekf_local"]
    assert outcome.result.ate_rmse("wheel", "ekf_local") is not None
    # Every sentence is about this run: no LiDAR, no landmarks, ekf_global skipped, the window.
    for absent in ("LiDAR", "landmark", "reflective", "thesis_replica"):
        assert absent not in page, absent
    skipped = f"Filters: ekf_local, ekf_global (skipped: {plan.planned('ekf_global').reason})."
    assert skipped in unescape(page)
    assert "compared with ekf_local, another estimate (differences, not errors)" in page
    assert "within t_max_diff_s = 0.02 s" in page and summary["t_max_diff_s"] == 0.02


def test_a_recording_run_without_an_experiment_is_named_after_the_recording(test_data: Path):
    from vinenav.commands.experiment import _experiment_config

    bag = test_data / "robot_localization" / "test2.bag"
    assert _experiment_config(None, bag, None, None).name == "test2"
    assert _experiment_config(None, bag, None, ["name=field_day"]).name == "field_day"
    given = CONFIGS_DIR / "experiments" / "thesis_replica.yaml"
    assert _experiment_config(given, bag, None, None).name == "thesis_replica"  # the user's YAML
    assert _experiment_config(None, None, None, None).name == "thesis_replica"  # the simulation


def test_jackal_recording_with_another_robots_description(test_data: Path, tmp_path: Path):
    """The Husky template names topics test2.bag lacks: those stages are skipped, each with
    the true reason (the named topic, and what the recording has instead)."""
    bag = test_data / "robot_localization" / "test2.bag"
    config = experiment_from_dict({"bag": str(bag), "robot": "husky_gnss_template"})
    plans: list = []
    run_experiment(
        ExperimentRequest(config=config, out_dir=tmp_path / "r", cache_dir=tmp_path / "c"),
        on_plan=plans.append,
    )
    plan = plans[0]
    wheel = ("wheel_odom: /husky_velocity_controller/odom, named by the robot description, is "
             "not in the recording; its nav_msgs/msg/Odometry topics: "
             "/jackal_velocity_controller/odom")  # fmt: skip
    assert plan.planned("wheel").reason == wheel
    assert plan.planned("gnss").reason == (
        "gnss: /navsat/fix, named by the robot description, is not in the recording; its "
        "sensor_msgs/msg/NavSatFix topics: none"
    )
    assert plan.planned("ekf_local").reason == (
        "missing input /odometry/wheel, the output of the wheel stage, which is skipped"
    )
    assert plan.roles["imu"].topic == "/imu/data"  # named and there
    # A topic given with --set that the recording lacks stops the run before any stage.
    from vinenav.errors import InputError

    config = experiment_from_dict({"bag": str(bag), "topics": {"imu": "/imu/dta"}})
    stages: list = []
    with pytest.raises(InputError, match=re.escape(
        "field 'topics.imu': /imu/dta (given with --set) is not in the recording; its "
        "sensor_msgs/msg/Imu topics: /imu/data"
    )):  # fmt: skip
        run_experiment(
            ExperimentRequest(config=config, out_dir=tmp_path / "x", cache_dir=tmp_path / "c"),
            on_stage=lambda *args: stages.append(args),
        )
    assert stages == [] and not (tmp_path / "x").exists()


# --- the simulated Husky, re-recorded as a foreign robot ----------------------------------------


def _rotated_imu(sample: ImuSample, frame: str) -> ImuSample:
    """The same IMU reading in a frame turned by R_X90 from the native one (T_native_new)."""
    R = R_X90.as_matrix()
    q = (Rotation.from_quat(sample.quat_xyzw) * R_X90).as_quat()
    rot = lambda v: R.T @ v  # noqa: E731
    cov = lambda c: R.T @ c @ R  # noqa: E731
    return ImuSample(
        sample.stamp_s, frame, q, cov(sample.orientation_cov),
        rot(sample.angular_velocity), cov(sample.angular_velocity_cov),
        rot(sample.linear_acceleration), cov(sample.linear_acceleration_cov),
    )  # fmt: skip


def _words(t: StaticTransform, child: str, turn: Rotation | None = None) -> list[object]:
    rot = Rotation.from_quat(t.quat_xyzw) * (turn or Rotation.identity())
    yaw, pitch, roll = rot.as_euler("ZYX")
    return [
        "/" + t.parent_frame,
        child,
        *t.translation_xyz.tolist(),
        float(yaw),
        float(pitch),
        float(roll),
    ]


@pytest.fixture(scope="module")
def native_and_foreign(tmp_path_factory: pytest.TempPathFactory, cache_dir: Path):
    root = tmp_path_factory.mktemp("foreign")
    sim = root / "sim"
    scenario = preset("thesis_straight").model_dump(mode="json")
    scenario["duration_s"] = 10.0
    scenario["sensors"]["camera"]["enabled"] = False
    scenario["sensors"]["gnss"]["fix_reacquire_s"] = 0.0  # RTK fixed from the start
    (root / "scenario.yaml").write_text(yaml.safe_dump(scenario), encoding="utf-8")
    run_simulate(SimulateRequest(out=sim, scenario_path=root / "scenario.yaml"))
    wheel = root / "wheel"
    run_wheel_odometry(WheelOdomRequest(bag=sim, out_bag=wheel))
    tf = {t.child_frame: t for t in read_static_transforms(sim)}
    foreign = root / "foreign"
    with BagWriter(foreign) as writer:
        stream = [*read_samples(sim, [SIM_TOPICS.imu, SIM_TOPICS.gnss, SIM_TOPICS.ground_truth]),
                  *read_samples(wheel, None)]  # fmt: skip
        stream.sort(key=lambda message: message.sample.stamp_s)
        for topic, sample in ((m.topic, m.sample) for m in stream):
            if isinstance(sample, ImuSample):
                writer.write(FOREIGN["imu"], _rotated_imu(sample, "/imu_rotated"))
            elif isinstance(sample, NavSatFixSample):
                writer.write(FOREIGN["gnss"], _with_frame(sample, "/gps"))
            elif topic == SIM_TOPICS.ground_truth:
                writer.write(FOREIGN["ground_truth"], _odom_frames(sample, "/map", "/base_link"))
            elif isinstance(sample, OdometrySample):
                writer.write(FOREIGN["wheel_odom"], _odom_frames(sample, "/odom", "/base_link"))
        # The antenna's lever arm only as a constant transform on /tf (no /tf_static), beside
        # one that moves (which is no mount).
        gps = tf["gps_link"]
        for k in range(10):
            mount = StaticTransform("/base_link", "/gps", gps.translation_xyz, gps.quat_xyzw)
            drift = StaticTransform("/odom", "/wobble", np.array([0.01 * k, 0, 0]), gps.quat_xyzw)
            writer.write_static_transforms([mount, drift], stamp_s=float(k), topic="/tf")
    robot = {
        "name": "foreign_husky",
        "topics": FOREIGN,
        "static_transforms": [_words(tf["imu_link"], "/imu_rotated", R_X90)],
        # A real robot's datum is surveyed or the first fix; here it is the simulator's.
        "gnss": {
            "params": str(CONFIGS_DIR / "navsat_rtk.yaml"),
            "datum": [float(read_bag_metadata(sim)[k]) for k in DATUM_KEYS],
        },
        "filters": {"ekf_gps": str(CONFIGS_DIR / "thesis_ekf_gps.yaml")},
    }
    (root / "robot.yaml").write_text(yaml.safe_dump(robot), encoding="utf-8")
    common = {"groundtruth_methods": [], "alignments": ["posyaw"]}
    native = experiment_from_dict({"name": "native", "bag": str(sim), "robot": "husky_sim",
                                   "filters": robot["filters"], **common})  # fmt: skip
    other = experiment_from_dict({"name": "foreign", "bag": str(foreign),
                                  "robot": str(root / "robot.yaml"), **common})  # fmt: skip
    out = {}
    for name, config in (("native", native), ("foreign", other)):
        out[name] = run_experiment(
            ExperimentRequest(config=config, out_dir=root / f"report_{name}", cache_dir=cache_dir)
        )
    return root, out


def _with_frame(sample: NavSatFixSample, frame: str) -> NavSatFixSample:
    return NavSatFixSample(**{**sample.__dict__, "frame_id": frame})


def _odom_frames(sample: OdometrySample, frame: str, child: str) -> OdometrySample:
    return OdometrySample(**{**sample.__dict__, "frame_id": frame, "child_frame_id": child})


def test_foreign_robot_gives_the_native_trajectories(native_and_foreign):
    root, outcomes = native_and_foreign
    plan = outcomes["foreign"].plan
    assert plan is not None
    assert plan.frames["imu"] == "imu_rotated" and plan.frames["gnss"] == "gps"
    sources = "\n".join(plan.transforms)
    assert "base_link -> gps" in sources and "constant on /tf" in sources
    assert "wobble" not in sources  # a transform that moves is not a mount
    assert plan.frames["wheel_odom"].startswith("base_link")
    for name in ("wheel", "gnss", "ekf_gps"):
        native, foreign = _tum(root / "report_native", name), _tum(root / "report_foreign", name)
        assert native.shape == foreign.shape and native.shape[0] > 10, name
        assert np.max(np.abs(native - foreign)) <= 1e-9, name
    assert outcomes["foreign"].result.reference == "truth"
    assert outcomes["foreign"].result.ate_rmse("ekf_gps", "truth") == pytest.approx(
        outcomes["native"].result.ate_rmse("ekf_gps", "truth"), abs=1e-9
    )


def test_user_filter_gets_the_descriptions_imu_mount(native_and_foreign, cache_dir: Path):
    """Without the mount a 90-degree-rolled IMU puts gravity on the wrong axis and the heading
    in the wrong plane (the filter went 120 m off); with it, the user's filter is the native
    one."""
    root, _ = native_and_foreign
    robot = yaml.safe_load((root / "robot.yaml").read_text(encoding="utf-8"))
    filters = {"mine": str(CONFIGS_DIR / "thesis_ekf_gps.yaml")}
    config = experiment_from_dict(
        {"name": "user", "bag": str(root / "foreign"), "robot": str(root / "robot.yaml"),
         "filters": filters, "groundtruth_methods": [], "alignments": ["posyaw"]}
    )  # fmt: skip
    outcome = run_experiment(
        ExperimentRequest(config=config, out_dir=root / "user", cache_dir=cache_dir)
    )
    assert (
        np.max(np.abs(_tum(root / "user", "mine") - _tum(root / "report_native", "ekf_gps")))
        <= 1e-9
    )
    assert outcome.result.ate_rmse("mine", "truth") < 0.05
    # Without the rotation in the description the IMU frame has no transform: refused.
    robot["static_transforms"] = []
    (root / "no_mount.yaml").write_text(yaml.safe_dump(robot), encoding="utf-8")
    config = experiment_from_dict({"name": "user", "bag": str(root / "foreign"),
                                   "robot": str(root / "no_mount.yaml"),
                                   "groundtruth_methods": []})  # fmt: skip
    from vinenav.errors import InputError

    with pytest.raises(InputError, match="imu frame 'imu_rotated'"):
        run_experiment(ExperimentRequest(config=config, out_dir=root / "x", cache_dir=cache_dir))
    assert not (root / "x").exists()
    assert math.isfinite(outcome.result.ate_rmse("mine", "truth") or math.nan)


def test_without_truth_the_rtk_fixes_are_the_reference(native_and_foreign, cache_dir: Path):
    root, outcomes = native_and_foreign
    robot = yaml.safe_load((root / "robot.yaml").read_text(encoding="utf-8"))
    robot["topics"]["ground_truth"] = ""  # this robot has no motion capture
    (root / "no_truth.yaml").write_text(yaml.safe_dump(robot), encoding="utf-8")
    common = {"bag": str(root / "foreign"), "robot": str(root / "no_truth.yaml"),
              "groundtruth_methods": [], "alignments": ["posyaw"]}  # fmt: skip
    config = experiment_from_dict({"name": "rtk", **common})
    rtk = run_experiment(
        ExperimentRequest(config=config, out_dir=root / "report_rtk", cache_dir=cache_dir)
    )
    assert rtk.result.reference == "rtk_gnss"
    assert rtk.plan is not None and rtk.plan.roles["ground_truth"].note == "none on this robot"
    assert "gnss" not in rtk.result.estimates  # not scored against itself
    # Every fix of this run is RTK fixed: the reference is the GNSS odometry itself, a few cm
    # from the truth, so the filter's score against it is close to its score against the truth.
    vs_rtk = rtk.result.ate_rmse("ekf_gps", "rtk_gnss")
    vs_truth = outcomes["native"].result.ate_rmse("ekf_gps", "truth")
    assert vs_rtk is not None and vs_truth is not None and vs_rtk < 0.05
    page = (root / "report_rtk" / "index.html").read_text(encoding="utf-8")
    assert 'data-reference="rtk_gnss"' in page
    # The page names the reference it had, and the GNSS filter, and nothing it did not have.
    assert "LiDAR" not in page and "There is no GPS filter" not in page
    assert "the estimates are compared with the RTK-fixed GNSS fixes." in page
    assert "The filter that fuses GNSS, ekf_gps, meets the RTK-level bound" in page
    # A reference file (the truth as TUM) gives the truth's numbers, under the file's name.
    truth = root / "mocap_run.tum"
    shutil.copy(root / "report_native" / "truth.tum", truth)
    given = run_experiment(ExperimentRequest(
        config=experiment_from_dict({"name": "file", **common, "reference": str(truth)}),
        out_dir=root / "report_file", cache_dir=cache_dir))  # fmt: skip
    assert given.result.reference == "file"
    assert given.result.ate_rmse("ekf_gps", "mocap_run") == pytest.approx(vs_truth, abs=1e-6)
    assert given.plan is not None and given.plan.reference_name == "mocap_run"
    summary = json.loads((root / "report_file" / "summary.json").read_text(encoding="utf-8"))
    assert summary["reference"] == "file" and summary["plan"]["reference_name"] == "mocap_run"
    assert "vs_mocap_run" in summary["estimates"]["ekf_gps"]
    # A file named like a stage is renamed, never mixed with it.
    wheel = root / "wheel.tum"
    shutil.copy(truth, wheel)
    clash = run_experiment(ExperimentRequest(
        config=experiment_from_dict({"name": "file", **common, "reference": str(wheel)}),
        out_dir=root / "report_clash", cache_dir=cache_dir))  # fmt: skip
    assert clash.result.ate_rmse("ekf_gps", "wheel_2") == pytest.approx(vs_truth, abs=1e-6)
    assert clash.result.ate_rmse("wheel", "wheel_2") is not None
    page = (root / "report_file" / "index.html").read_text(encoding="utf-8")
    assert f"the reference file {truth}." in page  # which file, not only that one was given


def test_constant_transforms_on_tf_are_mounts_and_moving_ones_are_not():
    q = np.array([0.0, 0.0, 0.0, 1.0])
    fixed = [StaticTransform("base_link", "gps", np.array([0.1, 0, 0.5]), sign * q)
             for sign in (1.0, -1.0, 1.0)]  # fmt: skip
    moving = [StaticTransform("odom", "base_link", np.array([0.1 * k, 0, 0]), q) for k in range(3)]
    found = constant_transforms([*fixed, *moving])
    assert [(t.parent_frame, t.child_frame) for t in found] == [("base_link", "gps")]
    shaken = [*fixed, StaticTransform("base_link", "gps", np.array([0.1, 0, 0.5 + 1e-3]), q)]
    assert constant_transforms(shaken) == []


def _as_ros1(bag: Path, out: Path) -> Path:
    """A ROS 1 copy of a rosbag2 recording (as a robot running ROS 1 records it), made by
    rosbags' own converter."""
    from rosbags.convert import convert
    from rosbags.typesys import Stores, get_typestore

    humble = get_typestore(Stores.ROS2_HUMBLE)
    convert([bag], out, "", 8, None, "file", humble, None, [], [], [], [])
    return out


def test_a_ros1_recording_with_gnss_gives_the_same_trajectories(native_and_foreign, cache_dir):
    """The user's ROS 1 bag is read together with the rosbag2 bags the stages write."""
    root, _ = native_and_foreign
    ros1 = _as_ros1(root / "foreign", root / "foreign_ros1.bag")
    config = experiment_from_dict(
        {"name": "ros1", "bag": str(ros1), "robot": str(root / "robot.yaml"),
         "groundtruth_methods": [], "alignments": ["posyaw"]}
    )  # fmt: skip
    outcome = run_experiment(
        ExperimentRequest(config=config, out_dir=root / "report_ros1", cache_dir=cache_dir)
    )
    assert outcome.plan is not None
    stage = outcome.plan.planned("ekf_gps")
    assert stage is not None and stage.runs
    native, ros1_run = _tum(root / "report_native", "wheel"), _tum(root / "report_ros1", "wheel")
    assert native.shape == ros1_run.shape and np.max(np.abs(native - ros1_run)) <= 1e-9
    # A ROS 1 bag keeps no order among messages logged at the same nanosecond (its index is per
    # connection): the simulator's IMU and fixes share stamps, so a fix may now come before the
    # IMU reading of its instant: the first fix then waits for a heading (its lever arm cannot
    # be removed without one), as it would live.
    native, ros1_run = _tum(root / "report_native", "gnss"), _tum(root / "report_ros1", "gnss")
    assert len(native) - 1 <= len(ros1_run) <= len(native)
    same = np.isin(native[:, 0], ros1_run[:, 0])
    assert np.max(np.abs(native[same] - ros1_run)) <= 2e-3
    # The filter starts from the origin and jumps to the first fix it fuses (0.2 s later here);
    # from then on the two runs agree to the millimetre.
    native, ros1_run = (
        _tum(root / "report_native", "ekf_gps"),
        _tum(root / "report_ros1", "ekf_gps"),
    )
    assert native.shape == ros1_run.shape
    later = native[:, 0] >= 0.5
    assert np.max(np.abs(native[later, 1:4] - ros1_run[later, 1:4])) <= 2e-3


def test_recorded_estimates_are_scored_beside_the_filters(native_and_foreign, cache_dir):
    """A robot's own recorded estimate (a pose topic of the recording), a trajectory file and
    a pose topic of another bag are scored as the filters are, each with the numbers of the
    trajectory it holds."""
    root, outcomes = native_and_foreign
    ros1 = root / "foreign_ros1.bag"
    if not ros1.exists():
        _as_ros1(root / "foreign", ros1)
    estimates = {
        "robot_odom": {"topic": FOREIGN["wheel_odom"]},
        "native_filter": {"file": str(root / "report_native" / "ekf_gps.tum")},
        "other_bag": {"file": str(ros1), "topic": FOREIGN["wheel_odom"]},
    }
    common = {"bag": str(root / "foreign"), "robot": str(root / "robot.yaml"),
              "groundtruth_methods": [], "alignments": ["posyaw"]}  # fmt: skip
    config = experiment_from_dict({"name": "recorded", **common, "estimates": estimates})
    plans: list = []
    outcome = run_experiment(
        ExperimentRequest(config=config, out_dir=root / "report_recorded", cache_dir=cache_dir),
        on_plan=plans.append,
    )
    text = "\n".join(plans[0].lines())
    assert f"robot_odom    <- {FOREIGN['wheel_odom']}  (recorded, scored as it is)" in text
    assert f"other_bag     <- {ros1}:{FOREIGN['wheel_odom']}" in text
    result, native = outcome.result, outcomes["native"].result
    wheel = native.ate_rmse("wheel", "truth")
    assert wheel is not None and wheel > 0.01
    assert result.ate_rmse("robot_odom", "truth") == pytest.approx(wheel, abs=1e-9)
    assert result.ate_rmse("other_bag", "truth") == pytest.approx(wheel, abs=1e-9)
    assert result.ate_rmse("native_filter", "truth") == pytest.approx(
        native.ate_rmse("ekf_gps", "truth"), abs=1e-9
    )
    assert (root / "report_recorded" / "robot_odom.tum").is_file()
    summary = json.loads((root / "report_recorded" / "summary.json").read_text(encoding="utf-8"))
    assert "vs_truth" in json.dumps(summary["estimates"]["native_filter"])


@pytest.mark.parametrize(
    ("source", "message"),
    [
        (
            {"topic": FOREIGN["imu"]},
            "expected a pose topic (it is sensor_msgs/msg/Imu; pose "
            f"topics there: {FOREIGN['wheel_odom']}, "
            f"{FOREIGN['ground_truth']})",
        ),
        ({"topic": "/robot/odometry/filtered"}, "the recording has no such topic"),
        ({"file": "missing.tum"}, "missing.tum: field 'estimates.mine': no such trajectory file"),
        ({}, "give a topic, a file, or both"),
        (
            {"topic": "odometry/filtered"},
            "expected a topic name starting with '/', got 'odometry/filtered'",
        ),
    ],
)
def test_a_bad_recorded_estimate_is_one_line_before_any_stage(
    native_and_foreign, cache_dir, source, message
):
    from vinenav.errors import InputError

    root, _ = native_and_foreign
    data = {"name": "bad", "bag": str(root / "foreign"), "robot": str(root / "robot.yaml"),
            "groundtruth_methods": [], "estimates": {"mine": source}}  # fmt: skip
    with pytest.raises(InputError, match=re.escape(message)):
        config = experiment_from_dict(data, root / "experiment.yaml")
        run_experiment(ExperimentRequest(config=config, out_dir=root / "x", cache_dir=cache_dir))
    assert not (root / "x").exists()


def test_a_recorded_estimate_may_not_take_a_stage_name(native_and_foreign, cache_dir):
    from vinenav.errors import InputError

    root, _ = native_and_foreign
    clash = {"ekf_gps": {"topic": FOREIGN["wheel_odom"]}}
    config = experiment_from_dict({"name": "clash", "bag": str(root / "foreign"),
                                   "robot": str(root / "robot.yaml"), "groundtruth_methods": [],
                                   "estimates": clash})  # fmt: skip
    with pytest.raises(InputError, match="'ekf_gps' is a stage or reference"):
        run_experiment(ExperimentRequest(config=config, out_dir=root / "x", cache_dir=cache_dir))
