"""robot_localization parameter YAML: layouts, string numbers, sizes, unknown keys, presets."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from vinenav.errors import InputError
from vinenav.io.rl_params import read_rl_params

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
SPEC_GPS_Q = [1.0, 1.0, 1e-3, 0.3, 0.3, 0.01, 0.5, 0.5, 0.1, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3]
SPEC_VO_Q = [0.5, 0.5, 1e-3, 0.3, 0.3, 0.01, 0.5, 0.5, 0.1, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3]
SPEC_P0 = [1.0, 1.0, 1e-9, 1.0, 1.0, 1e-9, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]

ROS2 = """
my_ekf:
  ros__parameters:
    frequency: 25
    sensor_timeout: 1e-1
    odom0: /wheel
    odom0_config: [false, false, false, false, false, false, true, true, false,
                   false, false, true, false, false, false]
    odom0_twist_rejection_threshold: 3
    imu0: /imu
    imu0_config: [false, false, false, true, true, true, false, false, false,
                  false, false, false, false, false, false]
    imu0_remove_gravitational_acceleration: true
    process_noise_covariance: [1e-2, 1e-2, 1e-3, 0.3, 0.3, 0.01, 0.5, 0.5, 0.1,
                               0.3, 0.3, 0.3, 0.3, 0.3, 0.3]
    mystery_key: 3
other_node:
  ros__parameters:
    delay: 3.0
"""


def write(tmp_path, text, name="p.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_ros2_layout_string_numbers_and_diagonal(tmp_path):
    params = read_rl_params(write(tmp_path, ROS2))
    assert params.node == "my_ekf" and params.frequency == 25.0 and params.sensor_timeout == 0.1
    assert params.process_noise_covariance is not None
    np.testing.assert_allclose(np.diag(params.process_noise_covariance)[:3], [1e-2, 1e-2, 1e-3])
    odom, imu = params.sensors
    assert odom.name == "odom0" and odom.topic == "/wheel" and odom.twist_rejection_threshold == 3.0
    assert odom.pose_rejection_threshold == math.inf
    assert imu.kind == "imu" and imu.remove_gravitational_acceleration
    assert any("mystery_key" in w for w in params.warnings)


def test_node_selection(tmp_path):
    path = write(tmp_path, ROS2)
    assert read_rl_params(path, node="my_ekf").node == "my_ekf"
    with pytest.raises(InputError, match="no node 'nope'"):
        read_rl_params(path, node="nope")
    with pytest.raises(InputError, match="not a robot_localization filter"):
        read_rl_params(path, node="other_node")
    two = ROS2 + ROS2.replace("my_ekf", "second_ekf").replace("other_node", "third")
    with pytest.raises(InputError, match="--node"):
        read_rl_params(write(tmp_path, two, "two.yaml"))


def test_ros1_flat_layout_and_full_matrix(tmp_path):
    flat = np.diag(np.arange(1, 16) * 0.01).ravel().tolist()
    text = (
        "frequency: 30\ntwo_d_mode: true\npose0: /gps\npose0_config: [true, true" + ", false" * 13
    )
    text += "]\npose0_rejection_threshold: 5\ninitial_estimate_covariance: " + str(flat) + "\n"
    params = read_rl_params(write(tmp_path, text))
    assert params.node == "" and params.two_d_mode
    assert params.sensors[0].pose_rejection_threshold == 5.0
    np.testing.assert_allclose(np.diag(params.initial_estimate_covariance), np.arange(1, 16) * 0.01)


@pytest.mark.parametrize(
    ("line", "key"),
    [
        ("process_noise_covariance: [1, 2, 3]", "process_noise_covariance"),
        ("odom0_config: [true, false]", "odom0_config"),
        ("frequency: fast", "frequency"),
        ("initial_state: [0, 0]", "initial_state"),
        ("filter_type: kalman", "filter_type"),
        ("frequency: -5", "frequency"),
    ],
)
def test_wrong_values_are_rejected_with_the_key(tmp_path, line, key):
    text = "frequency: 30\nodom0: /wheel\nodom0_config: [" + ", ".join(["true"] * 15) + "]\n"
    text = "\n".join(ln for ln in text.splitlines() if not ln.startswith(key.split(":")[0]))
    with pytest.raises(InputError) as err:
        read_rl_params(write(tmp_path, text + "\n" + line + "\n"))
    assert err.value.field == key


def test_not_robot_localization(tmp_path, test_data):
    with pytest.raises(InputError, match="not robot_localization filter parameters"):
        read_rl_params(test_data / "robot_localization" / "navsat_transform.yaml")
    with pytest.raises(InputError, match="not robot_localization"):
        read_rl_params(write(tmp_path, "- a list\n- of things\n"))
    with pytest.raises(InputError, match="not valid YAML"):
        read_rl_params(write(tmp_path, "a: [unclosed\n"))
    with pytest.raises(InputError, match="no such parameter file"):
        read_rl_params(tmp_path / "absent.yaml")


def test_reference_files_load(test_data):
    folder = test_data / "robot_localization"
    ekf = read_rl_params(folder / "test_ekf_localization_node_bag2.yaml")
    assert ekf.node == "test_ekf_localization_node_bag2_ekf" and ekf.frequency == 50.0
    assert ekf.initial_estimate_covariance[0, 0] == 1e-9  # written "1e-9": a string to PyYAML
    ukf = read_rl_params(folder / "test_ukf_localization_node_bag2.yaml")
    assert (ukf.filter_type, ukf.alpha, ukf.beta) == ("ukf", 0.001, 2.0)
    example = read_rl_params(folder / "ekf.yaml")
    assert [s.name for s in example.sensors] == ["odom0", "odom1", "pose0", "twist0", "imu0"]
    assert example.use_control and example.control_config[0]


@pytest.mark.parametrize(
    ("name", "q", "topics"),
    [
        ("thesis_ekf_gps.yaml", SPEC_GPS_Q, {"/odometry/wheel", "/odometry/gps", "/imu/data"}),
        ("thesis_ekf_vo.yaml", SPEC_VO_Q, {"/odometry/wheel", "/odometry/vo", "/imu/data"}),
    ],
)
def test_presets_hold_the_thesis_matrices(name, q, topics):
    params = read_rl_params(CONFIGS / name)
    np.testing.assert_array_equal(params.process_noise_covariance, np.diag(q))
    np.testing.assert_array_equal(params.initial_estimate_covariance, np.diag(SPEC_P0))
    assert {s.topic for s in params.sensors} == topics
    assert params.warnings == ()
    imu = next(s for s in params.sensors if s.kind == "imu")
    assert imu.config[3:6] == (True, True, True) and not any(imu.config[6:])


def test_the_fused_preset_holds_its_tuned_noise():
    """configs/fused.yaml: the thesis' Q except where the simulator's truth said otherwise (x, y,
    yaw, vyaw), and the covariance scales written beside each sensor."""
    params = read_rl_params(CONFIGS / "fused.yaml")
    q = list(SPEC_GPS_Q)
    q[0] = q[1] = 1e-5
    q[5], q[11] = 1e-6, 1e-3
    np.testing.assert_array_equal(params.process_noise_covariance, np.diag(q))
    scales = {s.topic: s.covariance_scale for s in params.sensors}
    assert scales == {
        "/odometry/wheel": (1.0, 0.01, 1.0),
        "/odometry/gps": (16.0, 1.0, 1.0),
        "/odometry/vo": (1.0, 2.0, 1.0),
        "/imu/data": (1e4, 1.0, 1.0),
    }
    assert params.warnings == ()


FLAT = """frequency: 30
two_d_mod: true
odom0: /wheel
odom0_config: [false, false, false, false, false, false, true, true, false,
               false, false, true, false, false, false]
odom0_relatve: true
"""


def test_misspelled_keys_warn_with_the_closest_known_key(tmp_path):
    params = read_rl_params(write(tmp_path, FLAT))
    assert "unknown parameter 'two_d_mod' ignored (did you mean two_d_mode?)" in params.warnings
    assert (
        "unknown or orphan sensor parameter 'odom0_relatve' ignored (did you mean odom0_relative?)"
        in params.warnings
    )
    assert params.two_d_mode is False  # ignored, as robot_localization ignores it


def test_strict_makes_an_unknown_key_an_error_naming_it(tmp_path):
    path = write(tmp_path, FLAT)
    with pytest.raises(InputError) as info:
        read_rl_params(path, strict=True)
    assert str(info.value) == (
        f"{path}: field 'two_d_mod': unknown parameter 'two_d_mod' (did you mean two_d_mode?); "
        "--strict refuses it"
    )
    read_rl_params(
        write(tmp_path, FLAT.replace("two_d_mod", "two_d_mode").replace("relatve", "relative")),
        strict=True,
    )


@pytest.mark.parametrize(
    ("values", "where"),
    [
        ("[1, 1, 1, 1, 1, -0.5, 1, 1, 1, 1, 1, 1, 1, 1, 1]", "value 5 (variance of yaw)"),
        (str([0.0] * 6 * 16 + [-1e-3] + [0.0] * (225 - 97)), "entry [6][6] (variance of vx)"),
    ],
)
def test_negative_variances_are_refused_naming_the_index(tmp_path, values, where):
    for key in ("process_noise_covariance", "initial_estimate_covariance"):
        path = write(tmp_path, FLAT.replace("two_d_mod", "two_d_mode") + f"{key}: {values}\n")
        with pytest.raises(InputError, match=rf"field '{key}': {re.escape(where)} is negative"):
            read_rl_params(path)


def test_a_yaml_syntax_error_is_one_line_with_line_and_column(tmp_path):
    path = write(tmp_path, "frequency: 30\nodom0: /wheel\nodom0_config: [true, false\nimu0: x\n")
    with pytest.raises(InputError) as info:
        read_rl_params(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}:4: column ") and "not valid YAML" in message


def test_frame_names_lose_their_leading_slash(tmp_path):
    path = tmp_path / "slashes.yaml"
    path.write_text(
        "ekf:\n  ros__parameters:\n    odom0: /odom\n    map_frame: /map\n"
        "    odom_frame: /odom\n    base_link_frame: //base_link\n",
        encoding="utf-8",
    )
    params = read_rl_params(path)
    assert (params.map_frame, params.odom_frame, params.base_link_frame) == (
        "map",
        "odom",
        "base_link",
    )
    assert params.world_frame == "odom"


def _frames_yaml(tmp_path: Path, extra: str) -> Path:
    path = tmp_path / "frames.yaml"
    path.write_text("ekf:\n  ros__parameters:\n    odom0: /odom\n" + extra, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    "extra",
    [
        "    odom_frame: map\n",
        "    base_link_frame: odom\n",
        "    base_link_frame_output: map\n",
    ],
)
def test_frames_robot_localization_stops_on_are_one_clear_error(tmp_path, extra):
    path = _frames_yaml(tmp_path, extra)
    with pytest.raises(InputError, match="must be distinct") as caught:
        read_rl_params(path)
    assert caught.value.path == str(path)


def test_a_world_frame_that_is_neither_map_nor_odom_is_said(tmp_path):
    params = read_rl_params(_frames_yaml(tmp_path, "    world_frame: odm\n"))
    assert params.world_frame == "odm"  # robot_localization runs with it: so does vinenav
    assert any("world_frame 'odm' is neither" in w for w in params.warnings), params.warnings
    clean = read_rl_params(_frames_yaml(tmp_path, "    world_frame: map\n"))
    assert not any("world_frame" in w for w in clean.warnings), clean.warnings


def test_ukf_parameters_without_filter_type_say_the_ekf_runs(tmp_path):
    params = read_rl_params(_frames_yaml(tmp_path, "    alpha: 0.001\n    kappa: 0\n"))
    assert params.filter_type == "ekf"
    assert any("alpha, kappa set but no filter_type" in w for w in params.warnings)
    chosen = read_rl_params(_frames_yaml(tmp_path, "    filter_type: ukf\n    alpha: 0.001\n"))
    assert chosen.filter_type == "ukf" and not any("filter_type" in w for w in chosen.warnings)
