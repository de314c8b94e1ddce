"""The experiment end to end on shortened simulated runs: accuracy bounds, caching, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vinenav.errors import InputError
from vinenav.evaluation.intervals import degraded_intervals
from vinenav.evaluation.result import SCHEMA_VERSION, ExperimentResult
from vinenav.pipeline.experiment import ExperimentRequest, run_experiment
from vinenav.pipeline.experiment_config import (
    DEFAULT_EXPERIMENT,
    apply_settings,
    experiment_from_dict,
    load_experiment,
)
from vinenav.pipeline.experiment_setup import resolve_setup


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("stage_cache")


@pytest.fixture(scope="module")
def thesis_run(tmp_path_factory: pytest.TempPathFactory, cache_dir: Path):
    """The thesis replica shortened to 8 s (3.2 m past the first landmark), all stages."""
    config = apply_settings(load_experiment(DEFAULT_EXPERIMENT), {"duration_s": 8.0})
    out = tmp_path_factory.mktemp("thesis") / "report"
    statuses: dict[str, str] = {}
    outcome = run_experiment(
        ExperimentRequest(config=config, out_dir=out, cache_dir=cache_dir),
        on_stage=lambda stage, status, _s: statuses.__setitem__(stage, status),
    )
    return config, outcome, statuses


def test_thesis_replica_meets_the_accuracy_bounds(thesis_run):
    _, outcome, statuses = thesis_run
    estimates = outcome.result.to_json()["estimates"]
    ate = {name: entry["vs_truth"]["ate"]["rmse"] for name, entry in estimates.items()}
    assert ate["ekf_gps"] <= 0.05
    assert ate["ekf_vo"] <= 0.15
    assert ate["ekf_fused"] <= 0.05
    assert ate["lidar_lsq"] <= 0.03
    for name in ("ekf_gps", "ekf_vo", "ekf_fused", "wheel", "vo", "gnss"):
        assert "vs_lidar" in estimates[name], name
    # SE(3) is scored too, except where a perfectly straight path leaves it undetermined.
    for name in ("ekf_gps", "ekf_vo", "ekf_fused", "vo", "gnss"):
        assert estimates[name]["by_alignment"]["se3"]["vs_truth"]["ate"]["n"] > 10, name
    assert set(estimates["ekf_gps"]["vs_truth"]["re"]) == {"0.5", "1", "1.5"}
    assert all(status == "done" for status in statuses.values()), statuses


def test_report_folder_holds_page_summary_and_trajectories(thesis_run):
    _, outcome, _ = thesis_run
    out = outcome.out_dir
    assert outcome.report_path == out / "index.html"
    saved = json.loads((out / "summary.json").read_text())
    assert saved == outcome.result.to_json()
    assert saved["schema_version"] == SCHEMA_VERSION
    assert ExperimentResult.from_json(saved) == outcome.result
    rmse = outcome.result.ate_rmse("ekf_gps", "truth")
    assert rmse == saved["estimates"]["ekf_gps"]["vs_truth"]["ate"]["rmse"]
    assert outcome.result.references()[0] == "truth"
    for name in ("truth", "lidar_lsq", "lidar_thesis", "ekf_gps", "ekf_vo", "ekf_fused", "vo"):
        assert (out / f"{name}.tum").stat().st_size > 100, name
    html = (out / "index.html").read_text()
    assert "1.411699" in html  # the thesis' own Table 2 printed beside ours


def test_rerun_takes_every_stage_from_the_cache(thesis_run, cache_dir, tmp_path):
    config, first, _ = thesis_run
    statuses: dict[str, str] = {}
    again = run_experiment(
        ExperimentRequest(config=config, out_dir=tmp_path / "again", cache_dir=cache_dir),
        on_stage=lambda stage, status, _s: statuses.__setitem__(stage, status),
    )
    stages = {k: v for k, v in statuses.items() if k not in ("evaluate", "report")}
    assert set(stages.values()) == {"cached"}, statuses
    assert again.result.estimates == first.result.estimates
    # A changed filter parameter reruns that filter, and only it.
    filters = resolve_setup(config).filters  # the husky_sim description's
    assert filters is not None
    original = filters["ekf_gps"]
    params = tmp_path / "ekf_gps_changed.yaml"
    text = original.read_text(encoding="utf-8")
    params.write_text(text.replace("frequency: 30.0", "frequency: 25.0"), encoding="utf-8")
    assert params.read_text(encoding="utf-8") != text
    changed = config.model_copy(update={"filters": {**filters, "ekf_gps": params}})
    statuses.clear()
    third = run_experiment(
        ExperimentRequest(config=changed, out_dir=tmp_path / "third", cache_dir=cache_dir),
        on_stage=lambda stage, status, _s: statuses.__setitem__(stage, status),
    )
    rerun = {k for k, v in statuses.items() if v != "cached"} - {"evaluate", "report"}
    assert rerun == {"ekf_gps"}, statuses
    new, old = third.result.to_json()["estimates"], first.result.to_json()["estimates"]
    assert new["ekf_gps"] != old["ekf_gps"]
    assert {k: v for k, v in new.items() if k != "ekf_gps"} == {
        k: v for k, v in old.items() if k != "ekf_gps"
    }


def test_users_recording_skips_stages_whose_topics_are_missing(test_data, cache_dir, tmp_path):
    config = apply_settings(
        load_experiment(DEFAULT_EXPERIMENT),
        {"bag": str(test_data / "robot_localization" / "test2.bag"), "scenario": None},
    )
    outcome = run_experiment(
        ExperimentRequest(config=config, out_dir=tmp_path / "user", cache_dir=cache_dir)
    )
    notes = " ".join(outcome.notes)
    for stage in ("gnss", "vo", "lidar_lsq", "ekf_gps", "ekf_vo", "ekf_fused"):
        assert f"{stage} skipped" in notes, stage
    # The Husky's joint states are not there; the Jackal's own wheel odometry is detected.
    assert outcome.plan is not None
    assert outcome.plan.roles["joint_states"].note == (
        "/wheel/joint_states, named by the robot description, is not in the recording; its "
        "sensor_msgs/msg/JointState topics: none"
    )
    wheel = outcome.plan.planned("wheel")
    assert wheel is not None and wheel.inputs == ("/jackal_velocity_controller/odom",)
    assert outcome.result.reference == "none"
    assert outcome.result.estimates == {}  # no reference, and no filter to compare with
    assert (tmp_path / "user" / "index.html").is_file()


def test_existing_output_folder_is_refused_and_kept(tmp_path, cache_dir):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("my own file")
    config = load_experiment(DEFAULT_EXPERIMENT)
    with pytest.raises(InputError, match="--overwrite"):
        run_experiment(ExperimentRequest(config=config, out_dir=out, cache_dir=cache_dir))
    assert (out / "notes.txt").read_text() == "my own file"


def test_typo_in_experiment_yaml_names_the_key(tmp_path):
    path = tmp_path / "exp.yaml"
    path.write_text("name: x\nscenario: {preset: thesis_straight}\nre_lenghts_m: [1.0]\n")
    with pytest.raises(InputError, match="re_lenghts_m") as info:
        load_experiment(path)
    assert "exp.yaml" in str(info.value)
    with pytest.raises(InputError, match="exactly one"):
        experiment_from_dict({"name": "x"})


def test_bag_without_any_usable_topic_is_an_error(tmp_path, cache_dir):
    from vinenav.io.rosbag.write import BagWriter
    from vinenav.types import StaticTransform

    bag = tmp_path / "empty_bag"
    with BagWriter(bag) as writer:
        writer.write_static_transforms(
            [StaticTransform("base_link", "laser", np.zeros(3), np.array([0, 0, 0, 1.0]))],
            stamp_s=1.0,
        )
    config = experiment_from_dict({"name": "x", "bag": str(bag)})
    with pytest.raises(InputError, match="no usable topic"):
        run_experiment(
            ExperimentRequest(config=config, out_dir=tmp_path / "o", cache_dir=cache_dir)
        )


def test_degraded_intervals_cover_float_fixes_and_silence():
    stamps = np.array([0.0, 0.2, 0.4, 0.6, 2.0, 2.2, 2.4])
    quality = np.array([4, 5, 5, 4, 4, 4, 0])
    intervals = degraded_intervals(stamps, quality != 4, 0.2)
    # Float at 0.2-0.6 s, silence from 0.6 to 2.0 s (merged: one span), no fix at 2.4 s.
    assert len(intervals) == 2
    assert intervals[0] == pytest.approx([0.2, 2.0])
    assert intervals[1] == pytest.approx([2.4, 2.6])


def test_gnss_outage_keeps_the_fused_error_bounded(tmp_path, cache_dir):
    """The outage scenario shortened: 12 m of drive with 5 m (12.5 s) under a closed canopy."""
    config = apply_settings(
        load_experiment(DEFAULT_EXPERIMENT.parent / "gnss_outage.yaml"),
        {
            "duration_s": 30.0,
            "groundtruth_methods": ["lsq"],
            "alignments": ["posyaw"],
            "scenario.overrides": {
                "plan": {"distance_m": 12.0},
                "vineyard": {"canopy_cover": [{"gap": 0, "x_start_m": 0.0, "x_end_m": 5.0}]},
                "sensors": {"gnss": {"fix_reacquire_s": 0.0}},
            },
        },
    )
    outcome = run_experiment(
        ExperimentRequest(config=config, out_dir=tmp_path / "outage", cache_dir=cache_dir)
    )
    degraded = outcome.result.gnss_degraded
    assert degraded is not None
    assert degraded.seconds >= 10.0
    assert degraded.max_error_m["ekf_fused"] <= 0.5
    assert "ekf_gps" in degraded.max_error_m
