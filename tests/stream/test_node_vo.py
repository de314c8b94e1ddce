"""``vinenav node``'s visual odometry without ROS: the front-end fed a simulated recording's camera
messages in record order publishes what ``vinenav vo`` computes offline on the bag, number for
number; bad camera input is counted and described once; its worker drops the oldest waiting frame
when it falls behind; and its configuration is checked before ROS starts."""

from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from vinenav.errors import InputError
from vinenav.io.rosbag.read import read_samples, read_static_transforms
from vinenav.odometry.config_files import read_vo_config
from vinenav.odometry.visual.inputs import RgbdFrame
from vinenav.odometry.visual.options import FeatureType, LiveVoConfig, VoOptions
from vinenav.odometry.visual.worker import TrackerWorker
from vinenav.pipeline.node import NodeRequest, prepare_node
from vinenav.pipeline.node_vo import VoFrontend
from vinenav.pipeline.simulate import SimulateRequest, run_simulate
from vinenav.pipeline.vo import VoRequest, run_vo
from vinenav.recording import SIM_TOPICS
from vinenav.types import CameraInfoSample, ImageSample

CAMERA_TOPICS = [SIM_TOPICS.colour, SIM_TOPICS.depth, SIM_TOPICS.camera_info]
FIELDS = ("position_xyz", "quat_xyzw", "pose_cov", "linear_velocity", "angular_velocity",
          "twist_cov")  # fmt: skip


@pytest.fixture(scope="module")
def camera_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bag = tmp_path_factory.mktemp("sim") / "straight"
    run_simulate(SimulateRequest(out=bag, preset="thesis_straight", duration_s=2.0, camera=True))
    return bag


def run_frontend(frontend: VoFrontend, stream: list[tuple[str, object]], expected: int) -> list:
    frontend.start()
    try:
        for topic, sample in stream:
            frontend.feed(topic, sample)
        out = []
        deadline = time.monotonic() + 120.0
        while frontend.counts()["tracked"] < expected and time.monotonic() < deadline:
            out += frontend.outputs_of(frontend.wait(0.5))
        out += frontend.outputs_of(frontend.wait(0.1))
        return out
    finally:
        frontend.close()


def test_the_node_front_end_publishes_what_vinenav_vo_computes(camera_run):
    offline = run_vo(VoRequest(camera_run)).odometry
    frontend = VoFrontend(LiveVoConfig(max_pending=1000))  # (fed faster than real time)
    for tf in read_static_transforms(camera_run):
        frontend.add_transform(tf)
    stream = [(m.topic, m.sample) for m in read_samples(camera_run, CAMERA_TOPICS)]
    live = run_frontend(frontend, stream, len(offline))
    assert len(live) == len(offline) >= 29
    for a, b in zip(live, offline, strict=True):
        assert (a.stamp_s, a.frame_id, a.child_frame_id) == (
            b.stamp_s,
            b.frame_id,
            b.child_frame_id,
        )
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    counts = frontend.counts()
    assert counts["published"] == counts["sent"] == counts["tracked"] == len(offline)
    assert counts["dropped"] == 0 and counts["lost"] == 0 and counts["worker_ms_median"] > 0
    assert frontend.warnings == []


def test_bad_camera_info_and_a_depth_of_another_size_are_counted_and_said_once(camera_run):
    stream = [(m.topic, m.sample) for m in read_samples(camera_run, CAMERA_TOPICS)][:60]
    bad: list[tuple[str, object]] = []
    for topic, sample in stream:
        if isinstance(sample, CameraInfoSample) and len(bad) < 30:
            sample = replace(sample, K=np.zeros((3, 3)))  # zero intrinsics
        if topic == SIM_TOPICS.depth and len(bad) >= 30:
            assert isinstance(sample, ImageSample)
            sample = replace(sample, data=np.asarray(sample.data)[:-8])  # another size
        bad.append((topic, sample))
    frontend = VoFrontend(LiveVoConfig())
    out = run_frontend(frontend, bad, 0)
    counts = frontend.counts()
    assert out == [] and counts["sent"] == 0
    assert counts["bad_camera_info"] == 10 and counts["before_camera_info"] == 10
    assert counts["size_mismatch"] == 10
    assert len(frontend.warnings) == 3
    assert "CameraInfo is not usable" in frontend.warnings[0]
    assert "focal lengths must be positive" in frontend.warnings[0]
    assert all("said once" in w for w in frontend.warnings)
    frontend.reject(SIM_TOPICS.colour, "unsupported image encoding 'yuv422'")
    assert frontend.counts()["bad_image"] == 1 and "yuv422" in frontend.warnings[-1]


def test_a_worker_that_falls_behind_drops_the_oldest_waiting_frame(camera_run):
    offline = run_vo(VoRequest(camera_run, max_frames=8))
    frames = [RgbdFrame(r.stamp_s, np.zeros((48, 64), np.uint8), np.ones((48, 64), np.float32))
              for r in offline.results]  # fmt: skip
    worker = TrackerWorker(VoOptions(), max_pending=2)
    try:
        worker.set_camera(offline.camera)
        dropped = [worker.submit(frame) for frame in frames]  # all at once: it falls behind
        results = []
        deadline = time.monotonic() + 60.0
        while worker.tracked + worker.dropped < len(frames) and time.monotonic() < deadline:
            results += worker.results(0.5)
    finally:
        worker.close()
    # the first went to the worker, the next two waited, each later one pushed out the oldest
    assert dropped == [False, False, False] + [True] * 5
    assert worker.submitted == 8 and worker.dropped == 5 and worker.tracked == 3
    assert [r.stamp_s for r in results] == [frames[i].stamp_s for i in (0, 6, 7)]


def test_vo_params_are_checked_before_ros_starts(tmp_path):
    config = read_vo_config(Path(__file__).parents[2] / "configs" / "husky_vo.yaml")
    assert config == LiveVoConfig()  # the shipped file: the simulator's topics, vo's defaults
    params = tmp_path / "vo.yaml"
    given = {"features": "orb", "max_features": 500, "max_pending": 3, "rgb_topic": "/rgb",
             "camera": [500, 500, 320, 240]}  # fmt: skip
    params.write_text(yaml.safe_dump(given))
    config = read_vo_config(params)
    assert config.options.features is FeatureType.ORB and config.options.max_features == 500
    assert (config.max_pending, config.rgb_topic, config.camera) == (
        3,
        "/rgb",
        (500, 500, 320, 240),
    )
    wrong = (({"featurs": "orb"}, "featurs"), ({"features": "surf"}, "features"),
             ({"max_pending": 0}, "max_pending"), ({"nndr": 2.0}, "nndr"),
             ({"camera": [1, 2]}, "camera"), ({"ba_fix_past": "yes"}, "ba_fix_past"))  # fmt: skip
    for bad, field in wrong:
        params.write_text(yaml.safe_dump(bad))
        with pytest.raises(InputError) as info:
            read_vo_config(params)
        assert info.value.field == field and str(info.value.path) == str(params)
    filters = tmp_path / "filter.yaml"
    filters.write_text(yaml.safe_dump({"odom0": "/odometry/vo", "odom0_config": [True] * 15}))
    params.write_text("max_pending: 1\n")
    setup = prepare_node(NodeRequest(filters, vo_params=params))
    (frontend,) = setup.frontends
    assert isinstance(frontend, VoFrontend) and frontend.output_topic == "odometry/vo"
    assert frontend.inputs == {SIM_TOPICS.colour: "image", SIM_TOPICS.depth: "image",
                               SIM_TOPICS.camera_info: "camera_info"}  # fmt: skip


def test_a_bad_vo_file_is_one_line_and_exit_2(tmp_path):
    filters = tmp_path / "filter.yaml"
    filters.write_text(yaml.safe_dump({"odom0": "/odometry/vo", "odom0_config": [True] * 15}))
    bad = tmp_path / "vo.yaml"
    bad.write_text("features: surf\n")
    result = subprocess.run(
        [sys.executable, "-m", "vinenav", "node", "--params", str(filters),
         "--vo-params", str(bad)],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "features" in lines[0] and str(bad) in lines[0], lines
