"""robot_localization's own regression: test2.bag (Jackal) with its EKF and UKF parameter files.

The expected final position and tolerance are robot_localization's own, read from the reference
YAML's ``*_pose`` node (its data file). Separately, as a refactoring guard (not evidence of
correctness), ``data/test2_final_positions.json`` pins vinenav's own final positions (recorded
before the filter core was optimised) to 1e-9 m, so that a speed-up cannot quietly change them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from vinenav.io.trajectories import read_tum
from vinenav.pipeline.fuse import FuseRequest, run_fuse

PINNED = json.loads((Path(__file__).parent / "data" / "test2_final_positions.json").read_text())


def expected(yaml_path):
    doc = yaml.safe_load(yaml_path.read_text())
    pose = next(v["ros__parameters"] for k, v in doc.items() if k.endswith("_pose"))
    return np.array([pose["final_x"], pose["final_y"], pose["final_z"]]), float(pose["tolerance"])


@pytest.mark.parametrize("filter_type", ["ekf", "ukf"])
def test_test2_bag_final_position(test_data, filter_type, tmp_path):
    folder = test_data / "robot_localization"
    params = folder / f"test_{filter_type}_localization_node_bag2.yaml"
    outcome = run_fuse(FuseRequest([folder / "test2.bag"], params, tum_path=tmp_path / "out.tum"))
    assert outcome.filter_type == filter_type
    final = np.array(outcome.final_position)
    point, tolerance = expected(params)
    assert np.linalg.norm(final - point) < tolerance  # robot_localization's own criterion
    assert outcome.counts["odom0"]["fused"] == 3060
    assert outcome.counts["imu0"]["rejected"] == 0
    assert outcome.warnings == []
    written = read_tum(tmp_path / "out.tum")
    assert len(written) == outcome.outputs
    np.testing.assert_allclose(written.positions_xyz[-1], final, rtol=0, atol=1e-12)
    # Refactoring guard: vinenav's own earlier result, to 1e-9 m.
    pinned = PINNED[filter_type]
    np.testing.assert_allclose(final, pinned["final_position"], rtol=0, atol=PINNED["tolerance_m"])
    assert outcome.final_stamp_s == pinned["final_stamp_s"]
    assert outcome.outputs == pinned["outputs"]


RL_LIVE = json.loads((Path(__file__).parent / "data" / "test2_rl_live.json").read_text())


def test_rl_ukf_correction_ends_where_robot_localizations_ukf_ends(test_data):
    """robot_localization's UKF ends 6 cm from its EKF on test2.bag; vinenav's textbook UKF stays
    with the EKF, its ``rl_ukf_correction`` mode follows robot_localization's UKF."""
    folder = test_data / "robot_localization"
    params = folder / "test_ukf_localization_node_bag2.yaml"
    bag = [folder / "test2.bag"]
    textbook = np.array(run_fuse(FuseRequest(bag, params)).final_position)
    rl_mode = np.array(run_fuse(FuseRequest(bag, params, rl_ukf_correction=True)).final_position)
    live_ukf, live_ekf = np.array(RL_LIVE["ukf"]), np.array(RL_LIVE["ekf"])
    assert np.linalg.norm(live_ukf - live_ekf) > 0.05  # the quirk, in robot_localization itself
    assert np.linalg.norm(textbook - live_ukf) > 0.05
    # within twice robot_localization's own run-to-run spread (measured 0.018 m)
    assert np.linalg.norm(rl_mode - live_ukf) < 2 * RL_LIVE["run_to_run_m"] + 0.002
    point, tolerance = expected(params)
    assert np.linalg.norm(rl_mode - point) < tolerance
