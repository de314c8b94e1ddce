"""The typed experiment result: JSON round trip, the vs-keys, schema version."""

from __future__ import annotations

import json

import pytest

from vinenav.errors import InputError
from vinenav.evaluation.result import (
    SCHEMA_VERSION,
    EstimateScores,
    ExperimentResult,
    GnssDegraded,
    Score,
    reference_key,
    reference_of_key,
)


def _score(rmse: float) -> Score:
    return Score(
        {"rmse": rmse, "max": 2 * rmse}, {"1": {"rmse": rmse / 2}}, {"1": {"rmse": 5.0}}, 7
    )


def _result() -> ExperimentResult:
    return ExperimentResult(
        experiment="demo",
        primary_alignment="posyaw",
        estimates={
            "ekf": EstimateScores(
                {"posyaw": {"truth": _score(0.1), "lidar_lsq": _score(0.2)},
                 "se3": {"truth": _score(0.3)}}
            ),
            "lidar_lsq": EstimateScores({"posyaw": {"truth": _score(0.01)}}),
        },
        notes=["vo skipped: no camera"],
        gnss_degraded=GnssDegraded([[1.0, 2.5]], 1.5, {"ekf": 0.4}),
        t_max_diff_s=0.02,
    )  # fmt: skip


def test_json_layout_is_summary_json():
    data = _result().to_json()
    assert data["schema_version"] == SCHEMA_VERSION
    ekf = data["estimates"]["ekf"]
    assert set(ekf) == {"vs_truth", "vs_lidar", "by_alignment"}
    assert ekf["vs_truth"]["ate"]["rmse"] == 0.1
    assert ekf["by_alignment"] == {"se3": {"vs_truth": _score(0.3).to_json()}}
    assert data["gnss_degraded"] == {"intervals_s": [[1.0, 2.5]], "seconds": 1.5,
                                     "max_error_m": {"ekf": 0.4}}  # fmt: skip
    assert data["t_max_diff_s"] == 0.02  # the association window of every score's n


def test_a_summary_without_the_window_still_reads():
    data = _result().to_json()
    del data["t_max_diff_s"]
    assert ExperimentResult.from_json(data).t_max_diff_s is None


def test_round_trip_through_json_text_is_equal():
    result = _result()
    back = ExperimentResult.from_json(json.loads(json.dumps(result.to_json())))
    assert back == result
    assert back.ate_rmse("ekf", "lidar_lsq") == 0.2
    assert back.ate_rmse("ekf", "lidar_thesis") is None
    assert back.primary("nothing", "truth") is None
    assert back.references() == ["truth", "lidar_lsq"]


@pytest.mark.parametrize("name", ["truth", "lidar_lsq", "lidar_thesis", "rtk_gnss", "file"])
def test_reference_keys_invert(name: str):
    assert reference_of_key(reference_key(name)) == name
    assert reference_key(name).startswith("vs_")


@pytest.mark.parametrize("version", [None, 0, 2, "1"])
def test_other_schema_versions_are_refused(version):
    data = _result().to_json()
    data["schema_version"] = version
    with pytest.raises(InputError, match="schema version") as info:
        ExperimentResult.from_json(data, "old/summary.json")
    assert info.value.field == "schema_version"
    assert info.value.path == "old/summary.json"


def test_malformed_result_names_the_file():
    data = _result().to_json()
    del data["estimates"]["ekf"]["vs_truth"]["n"]
    with pytest.raises(InputError, match="malformed result") as info:
        ExperimentResult.from_json(data, "x.json")
    assert info.value.path == "x.json"
