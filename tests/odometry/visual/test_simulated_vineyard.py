"""Simulated vineyard: the whole ``thesis_straight`` drive (9 m along a row) and a row U-turn
(``row_uturn_short``: two 6 m passes joined by a headland turn) recorded by ``vinenav simulate``,
the visual odometry scored against the simulator's ground truth: relative error over 1 m
sub-trajectories and the end-point drift, both as a percentage of the distance travelled."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vinenav import geometry
from vinenav.evaluation.alignment import AlignMethod
from vinenav.evaluation.evaluate import EvaluationOptions, evaluate
from vinenav.io.rosbag.poses import read_pose_topic
from vinenav.pipeline.simulate import SimulateRequest, run_simulate
from vinenav.pipeline.vo import VoOutcome, VoRequest, run_vo


@pytest.fixture(scope="module")
def straight_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bag = tmp_path_factory.mktemp("sim") / "thesis_straight"
    run_simulate(SimulateRequest(out=bag, preset="thesis_straight"))
    return bag


@pytest.fixture(scope="module")
def uturn_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bag = tmp_path_factory.mktemp("sim") / "row_uturn_short"
    run_simulate(SimulateRequest(out=bag, preset="row_uturn_short"))
    return bag


def drift_pct(bag: Path, outcome: VoOutcome) -> tuple[float, float, float]:
    """RMS of RE(1 m) (%), end-point error after anchoring the start (% of the path), path (m)."""
    ref = read_pose_topic(bag, "/ground_truth/odom")
    result = evaluate(ref, outcome.trajectory, EvaluationOptions(re_lengths_m=(1.0,)))
    re_pct = result.re["1"].trans_pct
    assert re_pct.size >= 20
    anchored = evaluate(
        ref, outcome.trajectory, EvaluationOptions(align=AlignMethod.ORIGIN, re_lengths_m=())
    )
    path_m = result.ref.length_m
    end_pct = 100.0 * float(anchored.ate.trans_m[-1]) / path_m
    return float(np.sqrt(np.mean(re_pct**2))), end_pct, path_m


@pytest.mark.slow
def test_drift_on_thesis_straight_is_under_one_percent(straight_run):
    outcome = run_vo(VoRequest(straight_run))
    assert outcome.stats.lost == 0 and outcome.stats.frames >= 15 * 22.5 - 2
    assert not np.allclose(outcome.T_base_cam, np.eye(4))  # the mount came from /tf_static
    re_rms, end_pct, path_m = drift_pct(straight_run, outcome)
    assert path_m > 8.5
    assert re_rms <= 1.0
    assert end_pct <= 1.0


@pytest.mark.slow
def test_drift_through_a_row_u_turn_is_under_one_percent(uturn_run):
    outcome = run_vo(VoRequest(uturn_run))
    assert outcome.stats.lost == 0
    re_rms, end_pct, path_m = drift_pct(uturn_run, outcome)
    assert path_m > 15.0
    assert re_rms <= 1.0
    assert end_pct <= 1.0
    # The robot came back along the next row: the odometry turned as the robot did.
    truth = read_pose_topic(uturn_run, "/ground_truth/odom")
    true_yaws = geometry.yaws_from_matrices(truth.rotations)
    yaws = geometry.yaws_from_matrices(outcome.trajectory.rotations)
    true_turn = float(geometry.wrap_angle(np.array([true_yaws[-1] - true_yaws[0]]))[0])
    turned = float(geometry.wrap_angle(np.array([yaws[-1] - yaws[0]]))[0])
    assert abs(abs(true_turn) - np.pi) < np.radians(10.0)
    assert abs(float(geometry.wrap_angle(np.array([turned - true_turn]))[0])) < np.radians(1.0)
