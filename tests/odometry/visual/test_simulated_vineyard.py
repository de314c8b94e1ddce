"""Simulated vineyard: a short ``thesis_straight`` drive recorded by ``vinenav simulate``, the
visual odometry scored against the simulator's ground truth (RE over 1 m sub-trajectories)."""

from __future__ import annotations

import numpy as np
import pytest

from vinenav.evaluation.alignment import AlignMethod
from vinenav.evaluation.evaluate import EvaluationOptions, evaluate
from vinenav.io.bags import read_pose_topic
from vinenav.pipeline.simulate import SimulateRequest, run_simulate
from vinenav.pipeline.vo import VoRequest, run_vo

DURATION_S = 5.0  # 2 m at 0.4 m/s: a second of 1 m sub-trajectories after the start


@pytest.fixture(scope="module")
def straight_run(tmp_path_factory):
    bag = tmp_path_factory.mktemp("sim") / "thesis_straight"
    run_simulate(SimulateRequest(out=bag, preset="thesis_straight", duration_s=DURATION_S))
    return bag


@pytest.mark.slow
def test_drift_on_thesis_straight_is_under_one_percent(straight_run):
    outcome = run_vo(VoRequest(straight_run))
    assert outcome.stats.lost == 0 and outcome.stats.frames >= 15 * DURATION_S - 2
    assert not np.allclose(outcome.T_base_cam, np.eye(4))  # the mount came from /tf_static
    ref = read_pose_topic(straight_run, "/ground_truth/odom")
    result = evaluate(ref, outcome.trajectory, EvaluationOptions(re_lengths_m=(1.0,)))
    re_pct = result.re["1"].trans_pct
    assert re_pct.size >= 5
    assert float(np.sqrt(np.mean(re_pct**2))) <= 1.0
    path_m = result.ref.length_m
    assert path_m > 1.8
    # Drift: both trajectories started at the same pose, the end-point error over the path.
    anchored = evaluate(
        ref, outcome.trajectory, EvaluationOptions(align=AlignMethod.ORIGIN, re_lengths_m=())
    )
    assert float(anchored.ate.trans_m[-1]) <= 0.01 * path_m
