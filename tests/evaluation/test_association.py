"""Association by stamps: vectorised code against plain loops that state the rules directly."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.errors import EvaluationError
from vinenav.evaluation.association import (
    AssociationMode,
    associate,
    nearest_indices,
    one_to_one_indices,
)
from vinenav.types import Trajectory


def nearest_loop(a: np.ndarray, b: np.ndarray, max_diff: float) -> tuple[list[int], list[int]]:
    """For each a, the closest b (earliest on ties) if within max_diff."""
    ia, ib = [], []
    for i, stamp in enumerate(a):
        diffs = np.abs(b - stamp)
        j = int(np.argmin(diffs))
        if diffs[j] <= max_diff:
            ia.append(i)
            ib.append(j)
    return ia, ib


def greedy_loop(a: np.ndarray, b: np.ndarray, max_diff: float) -> set[tuple[int, int]]:
    """All pairs closer than max_diff, taken closest first while both ends are free."""
    candidates = sorted(
        (abs(x - y), i, j)
        for i, x in enumerate(a)
        for j, y in enumerate(b)
        if abs(x - y) < max_diff
    )
    used_a, used_b, out = set(), set(), set()
    for _, i, j in candidates:
        if i not in used_a and j not in used_b:
            used_a.add(i)
            used_b.add(j)
            out.add((i, j))
    return out


# Whole-second stamps: differences are exact, so exact ties and boundary cases occur often.
grid_stamps = st.lists(st.integers(0, 400), min_size=1, max_size=60, unique=True).map(
    lambda v: np.sort(np.asarray(v, dtype=np.float64))
)


@settings(max_examples=200, deadline=None)
@given(a=grid_stamps, b=grid_stamps, max_diff=st.sampled_from([0.0, 1.0, 2.5, 10.0]))
def test_nearest_matches_loop(a, b, max_diff):
    ia, ib = nearest_indices(a, b, max_diff)
    la, lb = nearest_loop(a, b, max_diff)
    assert ia.tolist() == la
    assert ib.tolist() == lb


@settings(max_examples=150, deadline=None)
@given(a=grid_stamps, b=grid_stamps, max_diff=st.sampled_from([1.0, 2.5, 10.0]))
def test_one_to_one_matches_greedy_loop_and_is_unique(a, b, max_diff):
    ia, ib = one_to_one_indices(a, b, max_diff)
    assert set(zip(ia.tolist(), ib.tolist(), strict=True)) == greedy_loop(a, b, max_diff)
    assert len(set(ia.tolist())) == ia.size
    assert len(set(ib.tolist())) == ib.size
    assert np.all(np.diff(ia) > 0)


def traj(stamps: np.ndarray, name: str) -> Trajectory:
    n = stamps.size
    return Trajectory(stamps, np.zeros((n, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), name=name)


def test_offset_shifts_the_estimate_clock():
    ref = traj(np.arange(100) * 0.1, "ref")
    est = traj(np.arange(50) * 0.1 + 100.0, "est")
    with pytest.raises(EvaluationError, match="do not overlap"):
        associate(ref, est)
    assoc = associate(ref, est, t_offset_s=-97.0)
    assert len(assoc) == 50
    np.testing.assert_array_equal(assoc.ref_indices, np.arange(30, 80))
    np.testing.assert_array_equal(assoc.est_indices, np.arange(0, 50))


def test_nearest_may_reuse_a_pose_of_the_longer_trajectory():
    ref = traj(np.array([0.0, 1.0]), "ref")
    est = traj(np.array([0.998, 1.0, 1.004]), "est")
    nearest = associate(ref, est, t_max_diff=0.01)
    assert nearest.est_indices.tolist() == [1]  # ref is shorter: each ref pose gets one partner
    unique = associate(ref, est, t_max_diff=0.01, mode=AssociationMode.ONE_TO_ONE)
    assert unique.est_indices.tolist() == [1]
    longer_ref = traj(np.array([0.997, 0.999, 1.0, 1.003]), "ref")
    short_est = traj(np.array([1.0, 1.0004]), "est")
    reuse = associate(longer_ref, short_est, t_max_diff=0.01)
    assert reuse.ref_indices.tolist() == [2, 2]


def test_stampless_trajectories_pair_by_index_only_when_lengths_match():
    a = Trajectory(None, np.zeros((4, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (4, 1)), name="a")
    b = Trajectory(None, np.ones((4, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (4, 1)), name="b")
    assert associate(a, b).ref_indices.tolist() == [0, 1, 2, 3]
    c = Trajectory(None, np.ones((3, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (3, 1)), name="c")
    with pytest.raises(EvaluationError, match="different lengths"):
        associate(a, c)
