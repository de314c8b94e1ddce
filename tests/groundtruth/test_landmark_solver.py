"""Least-squares poses from ray-traced scans: exactness, covariance (NEES), gating, gaps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from tests.groundtruth.scans import (
    THESIS_LANDMARKS,
    Scanner,
    laser_pose,
    ray_trace,
    vine_trunks,
    world,
)
from vinenav.groundtruth.landmark_map import LandmarkMap
from vinenav.groundtruth.landmark_solver import solve_pose
from vinenav.groundtruth.range_offset import estimate_range_offset
from vinenav.groundtruth.reflectors import ReflectorOptions, extract_reflectors, with_range_offset
from vinenav.groundtruth.scan_localizer import localize_scans, relocalize
from vinenav.groundtruth.tracking import ScanStatus

MOUNT = np.array([0.35, 0.0, 0.0])  # the simulator's LiDAR mount (x 0.35 m ahead of base_link)
# An irregular layout on both sides of the alley (no symmetry: initialisation is unique).
EXACT = ReflectorOptions(radius_m=0.05, range_sigma_m=1e-6, range_bias_sigma_m=0.0)
SICK = ReflectorOptions(radius_m=0.05)  # 12 mm statistical, ±30 mm systematic (uniform)
SPREAD = np.array([[4.0, -0.8], [6.5, 1.0], [10.0, -0.9], [12.0, 0.9], [15.0, -0.7]])


def landmark_map(xy: np.ndarray, radius: float = 0.05) -> LandmarkMap:
    n = len(xy)
    ids = tuple(f"lm{k}" for k in range(n))
    return LandmarkMap(ids, xy.astype(float), np.full(n, radius), np.zeros((n, 2, 2)))


def alley_drive(n: int, x0: float = 3.0, x1: float = 12.0) -> np.ndarray:
    """Base poses along the alley with a gentle weave (25 Hz: choose n for the speed)."""
    x = np.linspace(x0, x1, n)
    y = 0.15 * np.sin(x)
    yaw = np.arctan2(0.15 * np.cos(x), 1.0)
    return np.column_stack((x, y, yaw))


def scans_along(poses, landmarks, rng=None, scanner=None, clutter=None, extra=None, **noise):
    centres, radii, inten = world(landmarks, 0.05, vine_trunks() if clutter is None else clutter)
    if extra is not None:  # reflective objects that are not in the map
        centres = np.vstack((centres, extra))
        radii = np.concatenate((radii, np.full(len(extra), 0.05)))
        inten = np.concatenate((inten, np.full(len(extra), 3000.0)))
    return [
        ray_trace(
            laser_pose(p, MOUNT),
            centres,
            radii,
            inten,
            stamp_s=10.0 + 0.04 * k,
            scanner=scanner,
            rng=rng,
            **noise,
        )
        for k, p in enumerate(poses)
    ]


def errors(result, truth):
    ok = result.ok
    d = result.poses[ok] - truth[ok]
    d[:, 2] = (d[:, 2] + math.pi) % (2 * math.pi) - math.pi
    return ok, d


def test_exact_scans_give_the_pose_to_a_millimetre():
    truth = alley_drive(160, 3.0, 9.4)  # 1.5 m/s
    refl = extract_reflectors(scans_along(truth, THESIS_LANDMARKS), EXACT)
    result = localize_scans(refl, MOUNT, landmark_map(THESIS_LANDMARKS), prior_pose=truth[0])
    ok, d = errors(result, truth)
    # Up to x = 9.5 every scan sees two landmarks or more (beyond, the first two fall behind
    # the 270° field of view).
    assert ok.all()
    assert np.abs(d[:, :2]).max() < 1e-3
    assert np.abs(d[:, :2]).max() < 1e-6  # in fact exact to rounding
    assert np.abs(d[:, 2]).max() < 1e-7
    assert set(result.landmark_scans) == {"lm0", "lm1", "lm2"}


def test_covariance_is_consistent_with_the_errors_nees():
    """SICK LMS111-like noise: 12 mm statistical + systematic uniform in ±30 mm (per landmark and
    scan), 0.5° beams, 270° field of view. The average NEES of (x, y, yaw) must be that of a
    χ²(3) variable (3), and the share above its 95 % quantile about 5 %."""
    rng = np.random.default_rng(7)
    n = 600
    truth = np.column_stack(
        (rng.uniform(2.0, 14.0, n), rng.uniform(-0.4, 0.4, n), rng.uniform(-0.3, 0.3, n))
    )
    scans = scans_along(
        truth, SPREAD, rng=rng, clutter=np.zeros((0, 2)), sigma_m=0.012, bias_max_m=0.03
    )
    # Far-apart stamps: every scan is solved from scratch (no tracking from the previous one).
    scans = [s.__class__(**{**s.__dict__, "stamp_s": 100.0 * k}) for k, s in enumerate(scans)]
    refl = extract_reflectors(scans, SICK)
    result = localize_scans(refl, MOUNT, landmark_map(SPREAD), prior_pose=None)
    ok, d = errors(result, truth)
    assert ok.mean() > 0.85  # the rest: one landmark in view (others hidden or cut)
    covs = result.covs[ok]
    nees = np.einsum("ki,kij,kj->k", d, np.linalg.inv(covs), d)
    # 600 samples: the mean of χ²(3) has a standard error of sqrt(6/600) = 0.1.
    assert 2.6 < nees.mean() < 3.4
    # (The uniform systematic error has lighter tails than a Gaussian: fewer than 5 % exceed.)
    assert 0.01 < np.mean(nees > chi2.ppf(0.95, 3)) < 0.08
    # And the errors themselves are those of a good reference: centimetre level.
    assert np.sqrt(np.mean(np.sum(d[:, :2] ** 2, axis=1))) < 0.03


def test_single_line_layout_needs_a_prior_to_break_its_symmetry():
    truth = alley_drive(10, 3.0, 3.4)
    refl = extract_reflectors(scans_along(truth, THESIS_LANDMARKS), EXACT)
    blind = localize_scans(refl, MOUNT, landmark_map(THESIS_LANDMARKS))
    # The 180° mirrored pose fits as well: no pose at all rather than a coin toss.
    assert ScanStatus.AMBIGUOUS in blind.status and not blind.ok.any()
    assert not np.isfinite(blind.poses).any()
    rough = truth[0] + [1.5, -1.0, math.nan]  # e.g. a single-point GNSS fix, no heading
    guided = localize_scans(refl, MOUNT, landmark_map(THESIS_LANDMARKS), prior_pose=rough)
    ok, d = errors(guided, truth)
    assert ok.sum() == sum(len(r) >= 2 for r in refl) and np.abs(d).max() < 1e-6


def test_one_landmark_in_view_is_a_gap_not_a_guess():
    # A 4 m range, 1 m/s from x = 1: first no landmark, then only the first one (at x = 6) is
    # in range, from x = 4.65 on the second too.
    truth = alley_drive(126, 1.0, 6.0)
    scanner = Scanner(range_max_m=4.0)
    scans = scans_along(truth, THESIS_LANDMARKS, scanner=scanner)
    refl = extract_reflectors(scans, EXACT)
    result = localize_scans(refl, MOUNT, landmark_map(THESIS_LANDMARKS), prior_pose=truth[0])
    counts = np.array([len(r) for r in refl])
    assert set(np.array(result.status)[counts == 1]) == {ScanStatus.TOO_FEW}
    assert np.isnan(result.poses[counts < 2]).all()
    ok, d = errors(result, truth)
    assert ok.sum() == (counts >= 2).sum() > 10
    assert np.abs(d[:, :2]).max() < 1e-6


def test_wrong_map_entry_is_rejected_by_the_gate_and_clutter_ignored():
    layout = np.array([[5.0, -0.8], [6.0, 1.0], [7.0, -0.9], [8.0, 1.0]])
    truth = alley_drive(50, 3.0, 5.0)
    wrong = layout.copy()
    wrong[2] += [0.0, 0.2]  # a landmark 20 cm off in the map: within the association gate
    # A reflective object that is not in the map, over a metre from every landmark.
    scans = scans_along(truth, layout, extra=np.array([[6.5, -0.2]]))
    refl = extract_reflectors(scans, EXACT)
    result = localize_scans(refl, MOUNT, landmark_map(wrong), prior_pose=truth[0])
    ok, d = errors(result, truth)
    assert ok.all()
    assert result.rejected_associations > 0.8 * len(truth)  # lm2, in every scan it is seen
    assert "lm2" not in result.landmark_scans
    assert np.abs(d[:, :2]).max() < 1e-6


def test_two_close_landmarks_far_away_are_ill_conditioned():
    pair = np.array([[15.0, -0.15], [15.0, 0.15]])
    truth = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]])
    refl = extract_reflectors(
        scans_along(
            truth,
            pair,
            rng=np.random.default_rng(0),
            sigma_m=0.012,
            bias_max_m=0.03,
            clutter=np.zeros((0, 2)),
        ),
        SICK,
    )
    result = localize_scans(refl, MOUNT, landmark_map(pair), prior_pose=truth[0])
    assert ScanStatus.ILL_CONDITIONED in result.status and not result.ok.any()


def test_on_the_fly_map_reproduces_the_motion():
    truth = alley_drive(150, 3.0, 9.0)
    refl = extract_reflectors(scans_along(truth, SPREAD), EXACT)
    result = localize_scans(refl, MOUNT, None)
    assert result.mapped_on_the_fly and len(result.landmarks) == len(SPREAD)
    ok = result.ok
    assert ok.all()
    # The map frame is base_link at the first scan: compare motions relative to it.
    c, s = math.cos(truth[0, 2]), math.sin(truth[0, 2])
    rel = (truth[:, :2] - truth[0, :2]) @ np.array([[c, -s], [s, c]])
    assert np.abs(result.poses[:, :2] - rel).max() < 1e-6
    np.testing.assert_allclose(result.poses[:, 2], truth[:, 2] - truth[0, 2], atol=1e-7)


def test_solve_pose_rejects_fewer_than_two_landmarks():
    with pytest.raises(ValueError, match="K>=2"):
        solve_pose(np.zeros((1, 2)), np.zeros((1, 2, 2)), np.zeros((1, 2)), np.eye(2)[None])


def test_common_range_offset_is_estimated_and_removed():
    # The simulator's systematic error: one offset (here +25 mm) for every beam of the run.
    rng = np.random.default_rng(3)
    truth = alley_drive(150, 3.0, 9.0)
    scans = scans_along(truth, SPREAD, rng=rng, sigma_m=0.012, offset_m=0.025)
    refl = extract_reflectors(scans, SICK)
    first = localize_scans(refl, MOUNT, landmark_map(SPREAD))
    offset = estimate_range_offset(refl, first, MOUNT)
    assert offset is not None and offset.scans > 100
    assert abs(offset.offset_m - 0.025) < max(3.0 * offset.sigma_m, 0.003)
    second = relocalize(with_range_offset(refl, offset.offset_m), MOUNT, first)
    (ok1, d1), (ok2, d2) = errors(first, truth), errors(second, truth)
    assert ok1.all() and ok2.all()
    rmse = [np.sqrt(np.mean(np.sum(d[:, :2] ** 2, axis=1))) for d in (d1, d2)]
    assert rmse[1] < 0.7 * rmse[0]
