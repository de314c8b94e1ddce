"""``vinenav fuse`` end to end, in a subprocess, on robot_localization's test2.bag."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from vinenav import geometry
from vinenav.errors import InputError
from vinenav.io.rosbag.poses import read_pose_topic
from vinenav.io.trajectories import read_tum
from vinenav.pipeline.static_tf import static_transforms_from_words


def vinenav(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "vinenav", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def test_fuse_command_on_test2_bag(test_data, tmp_path):
    folder = test_data / "robot_localization"
    result = vinenav(
        "fuse",
        folder / "test2.bag",
        "--params",
        folder / "test_ekf_localization_node_bag2.yaml",
        "--tum",
        tmp_path / "f.tum",
        "--out-bag",
        tmp_path / "f_bag",
        "--static-tf",
        "base_link",
        "imu_link",
        "0",
        "-0.3",
        "0.52",
        "-1.570796327",
        "0",
        "1.570796327",
        "--final-pose",
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    last = result.stdout.strip().splitlines()[-1].split()
    assert last[0] == "final_position"
    final = np.array([float(v) for v in last[1:]])
    assert np.linalg.norm(final - [1.0206, 3.4292, 0.7419]) < 0.1383
    assert "odom0" in result.stdout and "imu0" in result.stdout
    header = next(line for line in result.stdout.splitlines() if "sensor" in line)
    for column in ("messages", "fused", "gated", "unusable", "behind filter"):
        assert column in header, header
    rows = {line.split()[1]: line.split()[2:4] for line in result.stdout.splitlines()
            if line.strip().startswith(("│ odom0", "│ imu0"))}  # fmt: skip
    # one IMU message feeds up to three measurements, so fused may exceed messages
    assert set(rows) == {"odom0", "imu0"}
    tum = read_tum(tmp_path / "f.tum")
    bag = read_pose_topic(tmp_path / "f_bag", "/odometry/filtered")
    assert len(tum) == len(bag) > 3000
    np.testing.assert_allclose(bag.positions_xyz[-1], final, atol=1e-9)


@pytest.mark.parametrize("problem", ["topic", "params"])
def test_fuse_command_bad_input_exits_2(test_data, tmp_path, problem):
    folder = test_data / "robot_localization"
    params = folder / "navsat_transform.yaml"
    if problem == "topic":
        params = tmp_path / "p.yaml"
        params.write_text(
            "n:\n  ros__parameters:\n    odom0: /odometry/gps\n    odom0_config: ["
            + ", ".join(["true"] * 15)
            + "]\n"
        )
    result = vinenav("fuse", folder / "test2.bag", "--params", params, cwd=tmp_path)
    assert result.returncode == 2
    assert "vinenav: error:" in result.stderr
    assert ("/odometry/gps" if problem == "topic" else "not robot_localization") in result.stderr


def test_static_tf_words():
    bags, tfs = static_transforms_from_words(
        [
            "a.bag",
            "--static-tf",
            "base_link",
            "imu_link",
            "0",
            "-0.3",
            "0.52",
            "-1.570796327",
            "0",
            "1.570796327",
            "b.bag",
        ]
    )
    assert [b.name for b in bags] == ["a.bag", "b.bag"]
    (tf,) = tfs
    assert (tf.parent_frame, tf.child_frame) == ("base_link", "imu_link")
    np.testing.assert_allclose(tf.translation_xyz, [0.0, -0.3, 0.52])
    R = geometry.rotation_from_quat(tf.quat_xyzw)
    np.testing.assert_allclose(
        R, geometry.rotation_from_rpy(math.pi / 2, 0.0, -math.pi / 2), atol=1e-9
    )
    with pytest.raises(InputError, match="needs PARENT CHILD"):
        static_transforms_from_words(["a.bag", "--static-tf", "base_link", "imu_link", "0"])
    with pytest.raises(InputError, match="must be numbers"):
        static_transforms_from_words(["--static-tf", "a", "b", "x", "0", "0", "0", "0", "0"])


def test_fuse_help_explains_the_columns_and_strict_refuses_typos(test_data, tmp_path):
    help_text = vinenav("fuse", "--help", cwd=tmp_path).stdout
    assert "behind filter: measurements stamped before the filter's time" in " ".join(
        help_text.replace("│", " ").split()
    )
    folder = test_data / "robot_localization"
    params = tmp_path / "typo.yaml"
    text = (folder / "test_ekf_localization_node_bag2.yaml").read_text()
    params.write_text(
        text.replace("use_sim_time: true", "use_sim_time: true\n        two_d_mod: true")
    )
    loose = vinenav("fuse", folder / "test2.bag", "--params", params, cwd=tmp_path)
    assert loose.returncode == 0, loose.stderr
    assert "did you mean two_d_mode?" in loose.stdout
    strict = vinenav("fuse", folder / "test2.bag", "--params", params, "--strict", cwd=tmp_path)
    assert strict.returncode == 2
    assert strict.stderr.strip().splitlines() == [
        f"vinenav: error: {params}: field 'two_d_mod': unknown parameter 'two_d_mod' "
        "(did you mean two_d_mode?); --strict refuses it"
    ]
