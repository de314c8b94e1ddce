"""Whole runs: rates, stamps, determinism, bag contents, side files, interruption."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from vinenav.io.rosbag.read import (
    list_topics,
    read_bag_metadata,
    read_samples,
    read_static_transforms,
)
from vinenav.recording import SIM_TOPICS
from vinenav.sim import runner
from vinenav.sim.presets import preset
from vinenav.sim.scenario import Scenario
from vinenav.sim.scenario_files import scenario_from_dict

DURATION_S = 3.0


def _short(seed: int = 0, camera_rate: float = 15.0) -> Scenario:
    data = preset("thesis_straight").model_dump(mode="json")
    data["seed"] = seed
    data["duration_s"] = DURATION_S
    data["sensors"]["camera"].update({"width": 64, "height": 48, "rate_hz": camera_rate})
    return scenario_from_dict(data)


def _messages(bag: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    for message in read_samples(bag):
        out.setdefault(message.topic, []).append(message.sample)
    return out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    bag = tmp_path_factory.mktemp("sim") / "run"
    summary = runner.run_scenario(_short(), bag)
    return bag, summary, _messages(bag)


RATES = {
    SIM_TOPICS.ground_truth: 100.0, SIM_TOPICS.imu: 100.0, SIM_TOPICS.joint_states: 50.0,
    SIM_TOPICS.scan: 25.0, SIM_TOPICS.gnss: 5.0, SIM_TOPICS.colour: 15.0,
    SIM_TOPICS.depth: 15.0, SIM_TOPICS.camera_info: 15.0,
}  # fmt: skip


def test_every_topic_at_its_rate_with_monotonic_stamps(recorded):
    _, summary, messages = recorded
    assert set(messages) == set(RATES)
    for topic, rate in RATES.items():
        stamps = np.array([m.stamp_s for m in messages[topic]])
        assert np.all(np.diff(stamps) > 0.0), topic
        measured = (stamps.size - 1) / (stamps[-1] - stamps[0])
        assert measured == pytest.approx(rate, rel=0.01), topic
        assert stamps[-1] == pytest.approx(DURATION_S, abs=1.0 / rate), topic
        assert summary.counts[topic] == stamps.size
    assert summary.duration_s == pytest.approx(DURATION_S)


def test_topic_types_frames_and_static_transforms(recorded):
    bag, _, messages = recorded
    types = list_topics(bag)
    assert types[SIM_TOPICS.imu] == "sensor_msgs/msg/Imu"
    assert types[SIM_TOPICS.gnss] == "sensor_msgs/msg/NavSatFix"
    assert types[SIM_TOPICS.scan] == "sensor_msgs/msg/LaserScan"
    assert types[SIM_TOPICS.joint_states] == "sensor_msgs/msg/JointState"
    assert types[SIM_TOPICS.colour] == "sensor_msgs/msg/Image"
    assert types[SIM_TOPICS.camera_info] == "sensor_msgs/msg/CameraInfo"
    assert types[SIM_TOPICS.ground_truth] == "nav_msgs/msg/Odometry"
    assert types["/tf_static"] == "tf2_msgs/msg/TFMessage"
    children = {t.child_frame for t in read_static_transforms(bag)}
    assert children == {"imu_link", "gps_link", "laser", "camera_link",
                        "camera_color_optical_frame"}  # fmt: skip
    assert messages[SIM_TOPICS.colour][0].encoding == "rgb8"
    assert messages[SIM_TOPICS.colour][0].data.shape == (48, 64, 3)
    assert messages[SIM_TOPICS.depth][0].encoding == "16UC1"
    assert messages[SIM_TOPICS.joint_states][0].names[0] == "front_left_wheel"
    gt = messages[SIM_TOPICS.ground_truth][-1]
    assert (gt.frame_id, gt.child_frame_id) == ("map", "base_link")
    assert gt.linear_velocity[0] == pytest.approx(0.4 * 0.98, abs=0.06)


def test_metadata_and_side_files(recorded):
    bag, _, _ = recorded
    meta = read_bag_metadata(bag)
    scenario = _short()
    assert float(meta["datum_lat_deg"]) == scenario.datum.lat_deg
    assert float(meta["datum_lon_deg"]) == scenario.datum.lon_deg
    assert float(meta["datum_alt_m"]) == scenario.datum.alt_m
    assert scenario_from_dict(yaml.safe_load(meta["scenario"])) == scenario
    assert scenario_from_dict(yaml.safe_load((bag / "scenario.yaml").read_text())) == scenario
    lines = (bag / "landmarks.csv").read_text().splitlines()
    assert lines[0] == "id,x_m,y_m,radius_m"
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    np.testing.assert_allclose(rows[:, 1], [6.0, 9.0, 12.0])
    np.testing.assert_allclose(rows[:, 2], 1.25 - 0.8)


def _same(a, b) -> bool:
    for name in a.__dataclass_fields__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            if not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
                return False
        elif x != y and not (isinstance(x, float) and np.isnan(x) and np.isnan(y)):
            return False
    return True


def test_same_seed_same_messages_other_seed_other_noise(recorded, tmp_path):
    _, _, first = recorded
    runner.run_scenario(_short(), tmp_path / "again")
    again = _messages(tmp_path / "again")
    assert set(again) == set(first)
    for topic in first:
        assert len(again[topic]) == len(first[topic])
        assert all(_same(a, b) for a, b in zip(first[topic], again[topic], strict=True)), topic
    data = _short(seed=1).model_dump(mode="json")
    data["sensors"]["camera"]["enabled"] = False
    data["duration_s"] = 1.0
    runner.run_scenario(scenario_from_dict(data), tmp_path / "other")
    other = _messages(tmp_path / "other")
    imu_a = np.array([m.angular_velocity for m in first[SIM_TOPICS.imu][:101]])
    imu_b = np.array([m.angular_velocity for m in other[SIM_TOPICS.imu]])
    assert imu_a.shape == imu_b.shape and not np.allclose(imu_a, imu_b)


@pytest.mark.parametrize("jobs", [0, 1])
def test_interrupted_run_leaves_a_valid_shorter_bag(tmp_path, jobs):
    def stop(done_s: float, total_s: float) -> None:
        if done_s >= 1.0:
            raise KeyboardInterrupt

    bag = tmp_path / "cut"
    summary = runner.run_scenario(_short(), bag, on_progress=stop, jobs=jobs)
    assert summary.interrupted
    assert 1.0 <= summary.duration_s < 1.5
    gt = [m.sample for m in read_samples(bag, [SIM_TOPICS.ground_truth])]
    # with render workers, what followed the frames still in flight is dropped too
    held_back_s = 0.0 if jobs == 0 else (2 * jobs + 1) / 15.0
    assert 100 * (summary.duration_s - held_back_s) <= len(gt) <= 100 * summary.duration_s + 1
    assert np.all(np.diff([s.stamp_s for s in gt]) > 0)
    assert (bag / "landmarks.csv").is_file() and (bag / "scenario.yaml").is_file()


def test_camera_at_30_fps(tmp_path):
    data = _short(camera_rate=30.0).model_dump(mode="json")
    for name in ("lidar", "gnss", "imu", "wheels"):
        data["sensors"][name]["enabled"] = False
    data["duration_s"] = 2.0
    runner.run_scenario(scenario_from_dict(data), tmp_path / "cam")
    stamps = np.array(
        [m.sample.stamp_s for m in read_samples(tmp_path / "cam", [SIM_TOPICS.colour])]
    )
    assert stamps.size == 61
    np.testing.assert_allclose(np.diff(stamps), 1.0 / 30.0, atol=1e-9)


def test_render_workers_give_the_same_bag(recorded, tmp_path):
    _, _, first = recorded
    runner.run_scenario(_short(), tmp_path / "pooled", jobs=1)
    pooled = _messages(tmp_path / "pooled")
    for topic in (SIM_TOPICS.colour, SIM_TOPICS.depth, SIM_TOPICS.imu):
        assert len(pooled[topic]) == len(first[topic])
        assert all(_same(a, b) for a, b in zip(first[topic], pooled[topic], strict=True)), topic
