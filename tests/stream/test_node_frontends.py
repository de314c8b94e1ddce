"""``vinenav node``'s wheel and GNSS odometry: the same numbers as ``vinenav wheel-odom`` and
``vinenav gnss`` on the same messages, and their configuration checked before ROS starts."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import yaml

from tests.odometry.drive import DATUM, make_drive
from vinenav.errors import InputError
from vinenav.io.rosbag.write import BagWriter
from vinenav.io.trajectories import read_tum
from vinenav.pipeline.frontends import GnssRequest, WheelOdomRequest, run_gnss, run_wheel_odometry
from vinenav.pipeline.node import GnssFrontend, NodeRequest, WheelFrontend, prepare_node
from vinenav.recording import SIM_TOPICS

FILTER = {
    "odom0": "/odometry/wheel",
    "odom0_config": [False] * 6 + [True] * 6 + [False] * 3,
    "odom1": "/odometry/gps",
    "odom1_config": [True] * 3 + [False] * 12,
}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("frontends")
    (folder / "filter.yaml").write_text(yaml.safe_dump(FILTER))
    (folder / "wheel.yaml").write_text("frame_id: odom\n")  # (the defaults, as wheel-odom's)
    (folder / "navsat.yaml").write_text(yaml.safe_dump({"datum": list(DATUM)}))
    return folder


def test_front_ends_compute_what_the_offline_commands_compute(files, tmp_path):
    drive = make_drive(np.random.default_rng(11))
    stream = [(SIM_TOPICS.joint_states, s) for s in drive.joints]
    stream += [(SIM_TOPICS.imu, s) for s in drive.imu] + [(SIM_TOPICS.gnss, s) for s in drive.fixes]
    stream.sort(key=lambda item: item[1].stamp_s)
    bag = tmp_path / "rec"
    with BagWriter(bag) as writer:
        writer.write_static_transforms(drive.transforms)
        for topic, sample in stream:
            writer.write(topic, sample)
    run_wheel_odometry(WheelOdomRequest(bag, tum_path=tmp_path / "w.tum",
                                        config_path=files / "wheel.yaml"))  # fmt: skip
    run_gnss(GnssRequest(bag, tum_path=tmp_path / "g.tum", params_path=files / "navsat.yaml"))

    setup = prepare_node(NodeRequest(files / "filter.yaml", wheel_params=files / "wheel.yaml",
                                     navsat_params=files / "navsat.yaml"))  # fmt: skip
    wheel, gnss = setup.frontends
    assert isinstance(wheel, WheelFrontend) and isinstance(gnss, GnssFrontend)
    assert (wheel.output_topic, gnss.output_topic) == ("odometry/wheel", "odometry/gps")
    assert gnss.inputs == {SIM_TOPICS.gnss: "navsatfix", SIM_TOPICS.imu: "imu"}
    for tf in drive.transforms:  # (as /tf_static delivers them: after the stage was made)
        wheel.add_transform(tf)
        gnss.add_transform(tf)
    outputs: dict[str, list[np.ndarray]] = {"wheel": [], "gnss": []}
    for topic, sample in stream:
        for name, stage in (("wheel", wheel), ("gnss", gnss)):
            if topic in stage.inputs:
                out = stage.feed(topic, sample)
                if out is not None:
                    outputs[name].append(np.r_[out.stamp_s, out.position_xyz])
    for name, tum in (("wheel", "w.tum"), ("gnss", "g.tum")):
        offline = read_tum(tmp_path / tum)
        live = np.array(outputs[name])
        assert len(live) == len(offline.positions_xyz) > 10, name
        np.testing.assert_allclose(live[:, 0], offline.stamps_s, rtol=0, atol=1e-9)
        np.testing.assert_allclose(live[:, 1:], offline.positions_xyz, rtol=0, atol=1e-9)


def test_a_front_end_input_read_as_another_type_is_an_error(files, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text(yaml.safe_dump({"odom0": SIM_TOPICS.gnss, "odom0_config": [True] * 15}))
    with pytest.raises(InputError, match="/gps/fix is read as odom and as navsatfix"):
        prepare_node(NodeRequest(params, navsat_params=files / "navsat.yaml"))


def test_a_bad_front_end_file_is_one_line_and_exit_2(files, tmp_path):
    bad = tmp_path / "wheel.yaml"
    bad.write_text("wheel_radius_mm: 3\n")
    result = subprocess.run(
        [sys.executable, "-m", "vinenav", "node", "--params", str(files / "filter.yaml"),
         "--wheel-params", str(bad)],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "wheel_radius_mm" in lines[0] and str(bad) in lines[0], lines
