"""Invariants of alignment and relative error under random rigid and similarity transforms."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.synthetic import random_rotation, smooth_trajectory, transformed
from vinenav.evaluation.alignment import AlignMethod, estimate_alignment
from vinenav.evaluation.metrics import absolute_errors, relative_pose_errors, segment_errors
from vinenav.evaluation.pairs import DeltaUnit

BASE = smooth_trajectory(600)
seeds = st.integers(min_value=0, max_value=2**32 - 1)


@settings(max_examples=40, deadline=None)
@given(seed=seeds, scale=st.floats(min_value=0.05, max_value=20.0))
def test_sim3_alignment_recovers_transform_and_zero_ate(seed: int, scale: float):
    rng = np.random.default_rng(seed)
    rotation, translation = random_rotation(rng), rng.normal(0.0, 50.0, 3)
    # est = inverse of the similarity applied to the reference, so aligning est recovers it.
    moved = transformed(BASE, rotation, translation, scale)
    alignment = estimate_alignment(moved, BASE, AlignMethod.SIM3)
    np.testing.assert_allclose(alignment.rotation, rotation, atol=1e-9)
    np.testing.assert_allclose(alignment.translation, translation, atol=1e-7 * max(1.0, scale))
    assert alignment.scale == pytest.approx(scale, rel=1e-10)
    errors = absolute_errors(moved, alignment.apply(BASE))
    assert errors.trans_m.max() < 1e-8 * max(1.0, scale)
    assert errors.rot_rad.max() < 1e-7


@settings(max_examples=40, deadline=None)
@given(seed=seeds)
def test_se3_alignment_recovers_rigid_transform(seed: int):
    rng = np.random.default_rng(seed)
    rotation, translation = random_rotation(rng), rng.normal(0.0, 50.0, 3)
    moved = transformed(BASE, rotation, translation)
    alignment = estimate_alignment(moved, BASE, AlignMethod.SE3)
    np.testing.assert_allclose(alignment.rotation, rotation, atol=1e-9)
    np.testing.assert_allclose(alignment.translation, translation, atol=1e-8)
    assert alignment.scale == 1.0
    assert absolute_errors(moved, alignment.apply(BASE)).trans_m.max() < 1e-8


@settings(max_examples=40, deadline=None)
@given(seed=seeds, yaw=st.floats(min_value=-np.pi, max_value=np.pi))
def test_posyaw_alignment_recovers_yaw_and_translation(seed: int, yaw: float):
    rng = np.random.default_rng(seed)
    c, s = np.cos(yaw), np.sin(yaw)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    translation = rng.normal(0.0, 30.0, 3)
    moved = transformed(BASE, rotation, translation)
    alignment = estimate_alignment(moved, BASE, AlignMethod.POSYAW)
    assert np.arctan2(np.sin(alignment.yaw_rad - yaw), np.cos(alignment.yaw_rad - yaw)) == (
        pytest.approx(0.0, abs=1e-10)
    )
    np.testing.assert_allclose(alignment.translation, translation, atol=1e-8)
    assert absolute_errors(moved, alignment.apply(BASE)).trans_m.max() < 1e-8


@settings(max_examples=25, deadline=None)
@given(seed=seeds)
def test_rpe_and_re_are_invariant_to_a_global_rigid_transform(seed: int):
    rng = np.random.default_rng(seed)
    noisy_positions = BASE.positions_xyz + rng.normal(0.0, 0.05, BASE.positions_xyz.shape)
    est = type(BASE)(BASE.stamps_s, noisy_positions, BASE.quats_xyzw, name="est")
    moved = transformed(est, random_rotation(rng), rng.normal(0.0, 100.0, 3))
    for delta, unit in ((1.0, DeltaUnit.FRAMES), (0.5, DeltaUnit.METRES)):
        before = relative_pose_errors(BASE, est, delta, unit, pairs_from_reference=True)
        after = relative_pose_errors(BASE, moved, delta, unit, pairs_from_reference=True)
        np.testing.assert_array_equal(before.pairs, after.pairs)
        np.testing.assert_allclose(after.trans_m, before.trans_m, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(after.rot_rad, before.rot_rad, atol=1e-7)
    re_before = segment_errors(BASE, est, 1.0)
    re_after = segment_errors(BASE, moved, 1.0)
    np.testing.assert_allclose(re_after.trans_m, re_before.trans_m, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(re_after.yaw_rad, re_before.yaw_rad, atol=1e-7)
    assert re_before.trans_m.max() > 0.01  # the noise is visible, so the invariance means something
