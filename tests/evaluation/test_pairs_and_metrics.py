"""Pair selection against direct loops, and metrics against closed-form answers."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from vinenav.errors import EvaluationError
from vinenav.evaluation.alignment import AlignMethod
from vinenav.evaluation.evaluate import EvaluationOptions, evaluate
from vinenav.evaluation.metrics import absolute_errors, segment_errors
from vinenav.evaluation.pairs import (
    DeltaUnit,
    pairs_by_accumulation,
    pairs_by_path_all,
    select_pairs,
)
from vinenav.evaluation.stats import Statistics
from vinenav.types import Trajectory


def accumulate_loop(steps: np.ndarray, delta: float) -> list[tuple[int, int]]:
    ids, running = [0], 0.0
    for i, step in enumerate(steps, start=1):
        running += float(step)
        if running >= delta:
            ids.append(i)
            running = 0.0
    return list(itertools.pairwise(ids))


def closest_loop(distances: np.ndarray, delta: float, tol: float) -> list[tuple[int, int]]:
    out = []
    for i in range(distances.size - 1):
        ahead = distances[i + 1 :] - distances[i]
        k = int(np.argmin(np.abs(ahead - delta)))
        if abs(ahead[k] - delta) <= tol:
            out.append((i, i + 1 + k))
    return out


step_lists = st.lists(
    st.one_of(st.just(0.0), st.floats(min_value=0.0, max_value=0.3)), min_size=1, max_size=300
).map(np.asarray)


@settings(max_examples=200, deadline=None)
@given(steps=step_lists, delta=st.floats(min_value=0.01, max_value=2.0))
def test_consecutive_pairs_match_a_sequential_loop(steps, delta):
    assert [tuple(p) for p in pairs_by_accumulation(steps, delta).tolist()] == accumulate_loop(
        steps, delta
    )


@settings(max_examples=200, deadline=None)
@given(steps=step_lists, delta=st.floats(min_value=0.01, max_value=2.0))
def test_all_pairs_by_path_match_argmin_loop(steps, delta):
    distances = np.concatenate(([0.0], np.cumsum(steps)))
    got = [tuple(p) for p in pairs_by_path_all(distances, delta, 0.1 * delta).tolist()]
    assert got == closest_loop(distances, delta, 0.1 * delta)


def straight_line(
    n: int, step_m: float, yaw_rate_per_m: float = 0.0, scale: float = 1.0
) -> Trajectory:
    x = np.arange(n) * step_m
    yaw = yaw_rate_per_m * x
    heading = np.column_stack((np.cos(yaw), np.sin(yaw), np.zeros(n)))
    steps = np.vstack((np.zeros((1, 3)), heading[:-1] * step_m * scale))
    positions = np.cumsum(steps, axis=0)
    quats = Rotation.from_euler("z", yaw[:, None]).as_quat()
    return Trajectory(np.arange(n) * 0.1, positions, quats, name="line")


def test_re_of_a_one_percent_scale_drift_is_one_percent():
    ref = straight_line(401, 0.01)
    est = straight_line(401, 0.01, scale=1.01)
    for length in (0.5, 1.0, 1.5):
        re = segment_errors(ref, est, length)
        np.testing.assert_allclose(re.trans_pct, 1.0, rtol=1e-9)
        assert re.pairs.shape[0] == 401 - round(length / 0.01)
        np.testing.assert_allclose(re.yaw_rad, 0.0, atol=1e-12)


def test_re_yaw_of_a_heading_drift_grows_with_length():
    ref = straight_line(401, 0.01)
    est = straight_line(401, 0.01, yaw_rate_per_m=0.02)  # 0.02 rad of heading error per metre
    for length in (0.5, 1.0, 1.5):
        re = segment_errors(ref, est, length)
        np.testing.assert_allclose(re.yaw_rad, 0.02 * length, rtol=1e-6)


def test_ate_of_a_constant_offset_without_alignment():
    ref = straight_line(50, 0.1)
    est = Trajectory(ref.stamps_s, ref.positions_xyz + np.array([0.03, -0.04, 0.0]), ref.quats_xyzw)
    result = evaluate(ref, est, EvaluationOptions(align=AlignMethod.NONE, re_lengths_m=(1.0,)))
    np.testing.assert_allclose(result.ate.trans_m, 0.05, rtol=1e-12)
    assert result.summary()["ate"]["n"] == 50
    # A straight line leaves the roll about its axis unobservable: Umeyama SE(3) must refuse,
    # position + yaw is well posed.
    with pytest.raises(EvaluationError, match="collinear"):
        evaluate(ref, est, EvaluationOptions(align=AlignMethod.SE3, re_lengths_m=()))
    aligned = evaluate(ref, est, EvaluationOptions(align=AlignMethod.POSYAW, re_lengths_m=()))
    assert aligned.ate.trans_m.max() < 1e-12


def test_statistics_use_population_std():
    stats = Statistics.of(np.array([1.0, 2.0, 3.0, 4.0]))
    assert stats.std == pytest.approx(np.sqrt(1.25))
    assert stats.rmse == pytest.approx(np.sqrt(7.5))
    assert (stats.median, stats.min, stats.max, stats.sse, stats.n) == (2.5, 1.0, 4.0, 30.0, 4)
    with pytest.raises(EvaluationError):
        Statistics.of(np.array([]))


def test_delta_errors_are_explicit():
    line = straight_line(20, 0.1)
    with pytest.raises(EvaluationError, match="no pose pair"):
        select_pairs(line, 50.0, DeltaUnit.METRES)
    with pytest.raises(EvaluationError, match="integer"):
        select_pairs(line, 1.5, DeltaUnit.FRAMES)
    with pytest.raises(EvaluationError, match="180"):
        select_pairs(line, 200.0, DeltaUnit.DEGREES)
    with pytest.raises(EvaluationError, match="positive"):
        select_pairs(line, -1.0, DeltaUnit.METRES)


def test_too_short_re_length_is_a_note_not_a_failure():
    ref = straight_line(30, 0.01)
    result = evaluate(
        ref, ref, EvaluationOptions(align=AlignMethod.POSYAW, re_lengths_m=(0.1, 5.0))
    )
    assert set(result.re) == {"0.1"}
    assert any("5 m" in note for note in result.notes)
    assert absolute_errors(ref, ref).trans_m.max() == 0.0


def test_consecutive_pairs_are_exact_where_rounding_decides():
    # Sums of 0.1 are never exact: 0.1 + 0.1 + 0.1 > 0.3, while differences of a long cumulative
    # sum round the other way at some boundaries. The loop's answer must win every time.
    for step, delta in ((0.1, 0.3), (0.1, 0.7), (0.01, 0.05), (0.3, 0.9)):
        steps = np.full(5000, step)
        assert [tuple(p) for p in pairs_by_accumulation(steps, delta).tolist()] == accumulate_loop(
            steps, delta
        )
