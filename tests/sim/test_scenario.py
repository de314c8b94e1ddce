"""Scenario models: presets, the shipped YAML files, and one clear error per bad input."""

from __future__ import annotations

from pathlib import Path

import pytest

from vinenav.errors import InputError
from vinenav.sim.plans import plan_path
from vinenav.sim.presets import PRESETS, preset
from vinenav.sim.scenario import Scenario
from vinenav.sim.scenario_files import load_scenario, scenario_from_dict, scenario_yaml


def test_the_shipped_presets():
    assert PRESETS == ("gnss_outage", "row_uturn", "row_uturn_short", "serpentine",
                       "thesis_straight")  # fmt: skip


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_shipped_yaml_round_trips(name, tmp_path):
    from_file = preset(name)
    assert from_file.name == name
    dumped = tmp_path / "dump.yaml"
    dumped.write_text(scenario_yaml(from_file), encoding="utf-8")
    assert load_scenario(dumped) == from_file
    plan_path(from_file)  # every preset's plan stays in its field


def test_defaults_follow_the_thesis_and_devices():
    s = Scenario()
    assert s.vineyard.rows.spacing_m == 2.5
    assert (s.vineyard.rows.vine_spacing_min_m, s.vineyard.rows.vine_spacing_max_m) == (1.25, 1.35)
    assert (s.vineyard.landmarks.count, s.vineyard.landmarks.spacing_m) == (3, 3.0)
    assert s.vehicle.track_m * s.vehicle.track_multiplier == pytest.approx(1.07025)
    assert s.vehicle.wheel_radius_m == 0.1651
    sensors = s.sensors
    assert (sensors.wheels.rate_hz, sensors.imu.rate_hz, sensors.gnss.rate_hz) == (50, 100, 5)
    assert (sensors.lidar.rate_hz, sensors.camera.rate_hz, sensors.ground_truth.rate_hz) == (
        25, 15, 100,
    )  # fmt: skip
    assert (sensors.camera.width, sensors.camera.height) == (640, 480)
    assert sensors.lidar.statistical_sigma_m == 0.012
    assert sensors.lidar.systematic_max_m == 0.030
    thesis = preset("thesis_straight")
    path = plan_path(thesis)
    assert path.length_m == pytest.approx(9.0)
    assert path.points_xy[0, 0] == pytest.approx(thesis.vineyard.landmarks.first_x_m - 3.0)
    assert thesis.duration_s == pytest.approx(9.0 / 0.4)


def _error(data: dict, tmp_path: Path) -> str:
    path = tmp_path / "scenario.yaml"
    import yaml

    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(InputError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    return message


def test_negative_spacing_names_the_field(tmp_path):
    message = _error({"vineyard": {"rows": {"spacing_m": -1}}}, tmp_path)
    assert message.endswith("field 'vineyard.rows.spacing_m': must be > 0, got -1")


def test_unknown_key_names_the_field(tmp_path):
    message = _error({"sensors": {"lidar": {"rate": 25}}}, tmp_path)
    assert message.endswith("field 'sensors.lidar.rate': unknown key")


def test_rows_narrower_than_the_robot(tmp_path):
    message = _error({"vineyard": {"rows": {"spacing_m": 1.2}}}, tmp_path)
    assert "field 'vineyard.rows.spacing_m'" in message
    assert "0.67 m wide robot" in message


def test_wrong_type_and_bad_yaml(tmp_path):
    message = _error({"seed": "abc"}, tmp_path)
    assert "field 'seed'" in message and "'abc'" in message
    bad = tmp_path / "bad.yaml"
    bad.write_text("plan: [1, 2\n", encoding="utf-8")
    with pytest.raises(InputError, match="not valid YAML"):
        load_scenario(bad)


def test_plan_that_leaves_the_field():
    scenario = scenario_from_dict({"plan": {"kind": "straight", "distance_m": 60.0}})
    with pytest.raises(InputError) as info:
        plan_path(scenario, "s.yaml")
    assert "field 'plan.distance_m'" in str(info.value)
    assert "leaves the field" in str(info.value)
    with pytest.raises(InputError, match=r"plan\.passes"):
        scenario_from_dict(
            {"vineyard": {"rows": {"count": 3}}, "plan": {"kind": "serpentine", "passes": 3}}
        )


def test_cross_field_checks():
    with pytest.raises(InputError, match=r"vineyard\.landmarks\.gap"):
        scenario_from_dict({"vineyard": {"landmarks": {"gap": 2}}})
    with pytest.raises(InputError, match=r"plan\.speed_m_s"):
        scenario_from_dict({"plan": {"speed_m_s": 1.5}})
    with pytest.raises(InputError, match=r"camera\.rate_hz"):
        scenario_from_dict({"sensors": {"camera": {"rate_hz": 60}}})
