"""The robot_localization parameter model: defaults, validation naming the key, the control term."""

from __future__ import annotations

import math
from dataclasses import fields, replace

import numpy as np
import pytest

from vinenav.errors import InputError
from vinenav.filter_params import (
    DEFAULT_INITIAL_VARIANCE,
    DEFAULT_PROCESS_NOISE_DIAGONAL,
    STATE_SIZE,
    ControlConfig,
    FilterParams,
    SensorParams,
)
from vinenav.fusion.localizer import make_filter
from vinenav.io.rl_params import read_rl_params

ALL_TRUE = "[" + ", ".join(["true"] * 15) + "]"
IMU_AX_AY = (False,) * 12 + (True, True, False)
WHEEL = (False,) * 6 + (True, False, False, False, False, True) + (False,) * 3


def test_a_yaml_leaving_everything_out_gets_the_models_defaults(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(f"odom0: /wheel\nodom0_config: {ALL_TRUE}\n")
    params = read_rl_params(path)
    default = FilterParams()
    for f in fields(FilterParams):
        if f.name not in ("sensors", "warnings"):
            assert getattr(params, f.name) == getattr(default, f.name), f.name
    (sensor,) = params.sensors
    bare = SensorParams("odom0", "odom", "/wheel", (True,) * STATE_SIZE)
    assert sensor == bare


def test_world_frame_defaults_to_the_odom_frame(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(f"odom_frame: odom_x\nodom0: /wheel\nodom0_config: {ALL_TRUE}\n")
    assert read_rl_params(path).world_frame == "odom_x"


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"filter_type": "kalman"}, "filter_type"),
        ({"frequency": 0.0}, "frequency"),
        ({"frequency": math.inf}, "frequency"),
        ({"control_config": (True,) * 5}, "control_config"),
        ({"acceleration_gains": (1.0,) * 7}, "acceleration_gains"),
    ],
)
def test_bad_filter_values_raise_an_input_error_naming_the_parameter(change, key):
    with pytest.raises(InputError) as info:
        FilterParams(**change)
    assert info.value.field == key and info.value.path is None


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"kind": "gps"}, "imu0"),
        ({"config": (True,) * 14}, "imu0_config"),
        ({"covariance_scale": (1.0, 0.0, 1.0)}, "imu0_covariance_scale"),
    ],
)
def test_bad_sensor_values_raise_an_input_error_naming_the_parameter(change, key):
    with pytest.raises(InputError) as info:
        replace(SensorParams("imu0", "imu", "/imu", IMU_AX_AY), **change)
    assert info.value.field == key


def test_the_reader_names_the_file_of_a_value_the_model_refuses(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(
        f"odom0: /wheel\nodom0_config: {ALL_TRUE}\nodom0_covariance_scale: [1, -2, 1]\n"
    )
    with pytest.raises(InputError) as info:
        read_rl_params(path)
    assert str(info.value) == (
        f"{path}: field 'odom0_covariance_scale': "
        "scales must be 3 numbers > 0, got [1.0, -2.0, 1.0]"
    )


def test_no_control_term_without_use_control():
    assert FilterParams(control_config=(True,) * 6).control is None


def test_an_imu_measuring_an_acceleration_disables_the_control_of_that_axis():
    params = FilterParams(
        sensors=(
            SensorParams("odom0", "odom", "/wheel", WHEEL),
            SensorParams("imu0", "imu", "/imu", IMU_AX_AY),
        ),
        frequency=20.0,
        use_control=True,
        control_config=(True, True, True, False, False, True),
        acceleration_limits=(2.0,) * 6,
    )
    control = params.control
    assert control == ControlConfig(
        (False, False, True, False, False, True), 0.05, (2.0,) * 6, (1.0,) * 6, (1.0,) * 6,
        (1.0,) * 6,
    )  # fmt: skip
    # an odometry measuring accelerations does not count; the timeouts fall back in order
    odom_accel = replace(params, sensors=(SensorParams("odom0", "odom", "/w", IMU_AX_AY),))
    assert odom_accel.control is not None
    assert odom_accel.control.update_mask == params.control_config
    assert replace(params, sensor_timeout=0.3).control.timeout_s == 0.3  # type: ignore[union-attr]
    timeout = replace(params, sensor_timeout=0.3, control_timeout=0.7).control
    assert timeout is not None and timeout.timeout_s == 0.7


def test_the_model_is_what_the_filter_runs():
    """The filter takes the parameters as they are: its default Q and P0 are the model's."""
    flt = make_filter(FilterParams())
    np.testing.assert_array_equal(flt.process_noise, np.diag(DEFAULT_PROCESS_NOISE_DIAGONAL))
    np.testing.assert_array_equal(flt.covariance, np.eye(STATE_SIZE) * DEFAULT_INITIAL_VARIANCE)
