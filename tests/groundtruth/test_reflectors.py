"""Reflector extraction on exact ray-traced scans: gate, grouping, nearest beam, centre fit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.groundtruth.scans import Scanner, ray_trace, vine_trunks, world
from vinenav.errors import InputError
from vinenav.groundtruth.reflectors import ReflectorOptions, ScanReflectors, extract_reflectors
from vinenav.types import LaserScanSample

# Exact geometry, and a noise model that says so (1 µm range noise, no systematic error).
EXACT = ReflectorOptions(radius_m=0.05, range_sigma_m=1e-6, range_bias_sigma_m=0.0)


def assert_centres_match(refl: ScanReflectors, expected: np.ndarray) -> None:
    """Centres fitted on two beams or more are exact; a single beam's lies within its
    covariance (3σ)."""
    for centre, cov, beams in zip(refl.centres_xy, refl.centre_covs, refl.beam_counts, strict=True):
        error = expected[np.argmin(np.linalg.norm(expected - centre, axis=1))] - centre
        if beams >= 2:
            assert np.linalg.norm(error) < 1e-6
        else:
            assert error @ np.linalg.solve(cov, error) < 9.0


def test_centres_of_exact_scans_are_recovered_to_a_micrometre():
    rng = np.random.default_rng(1)
    landmarks = np.array([[4.0, 1.0], [6.0, -2.0], [1.5, 3.0], [-3.0, -1.0]])
    centres, radii, inten = world(landmarks, 0.05)
    poses = [
        np.array([rng.uniform(-1, 1), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)])
        for _ in range(20)
    ]
    scans = [ray_trace(p, centres, radii, inten, stamp_s=0.04 * k) for k, p in enumerate(poses)]
    found = extract_reflectors(scans, EXACT)
    assert len(found) == len(scans)
    for pose, refl in zip(poses, found, strict=True):
        c, s = math.cos(pose[2]), math.sin(pose[2])
        expected = (landmarks - pose[:2]) @ np.array([[c, -s], [s, c]])  # map -> scanner frame
        visible = np.abs(np.arctan2(expected[:, 1], expected[:, 0])) < math.radians(134)
        assert len(refl) == int(visible.sum())
        assert_centres_match(refl, expected)
        # The thesis' measurement: the nearest beam, at most one radius in front of the centre
        # (a single beam's centre is put πR/4 behind it).
        dist = np.linalg.norm(refl.nearest_xy, axis=1)
        np.testing.assert_allclose(dist, refl.nearest_ranges_m)
        gaps = np.linalg.norm(refl.centres_xy, axis=1) - dist
        assert np.all(gaps >= 0.05 * math.pi / 4 - 1e-9) and np.all(gaps <= 0.05 + 1e-9)


def test_low_intensity_clutter_is_gated_out():
    landmarks = np.array([[4.0, -0.8], [7.0, -0.8]])
    centres, radii, inten = world(landmarks, 0.05, vine_trunks())  # 30 trunks at 400
    xs = (0.0, 1.0, 2.0)
    scans = [ray_trace(np.array([x, 0.0, 0.0]), centres, radii, inten) for x in xs]
    for x, refl in zip(xs, extract_reflectors(scans, EXACT), strict=True):
        assert len(refl) == 2
        assert_centres_match(refl, landmarks - [x, 0.0])


def test_post_partly_behind_another_is_dropped_and_the_front_one_kept():
    # Two posts in almost the same direction: one at 3 m hides half of one at 5 m.
    centres, radii, inten = world(np.array([[3.0, 0.04], [5.0, -0.06]]), 0.05)
    scan = ray_trace(np.zeros(3), centres, radii, inten)
    (refl,) = extract_reflectors([scan], EXACT)
    assert len(refl) == 1
    assert np.linalg.norm(refl.centres_xy[0] - [3.0, 0.04]) < 1e-6


def test_intensity_gate_is_strict_and_configurable():
    centres, radii, _ = world(np.array([[3.0, 0.0]]), 0.05)
    scan = ray_trace(np.zeros(3), centres, radii, np.array([1500.0]))
    assert len(extract_reflectors([scan])[0]) == 0  # thesis: intensity > 1500
    assert len(extract_reflectors([scan], ReflectorOptions(intensity_threshold=1499.0))[0]) == 1


def test_single_beam_reflector_is_placed_behind_its_beam_with_a_wide_covariance():
    # Far away, only one 0.5° beam (10 cm apart at 11.5 m) hits a post of 2 cm radius.
    scanner = Scanner()
    angle = scanner.angles[300]
    centre = np.array([[11.5 * math.cos(angle), 11.5 * math.sin(angle)]])
    scan = ray_trace(np.zeros(3), *world(centre, 0.02))
    (refl,) = extract_reflectors([scan], ReflectorOptions(radius_m=0.02))
    assert refl.beam_counts.tolist() == [1]
    # The beam passes through the centre; the estimate assumes an unknown offset: πR/4 behind.
    assert np.linalg.norm(refl.centres_xy[0]) == pytest.approx(11.5 - 0.02 + 0.02 * math.pi / 4)
    across, along = np.linalg.eigvalsh(refl.centre_covs[0])
    distance = np.linalg.norm(refl.centres_xy[0])
    half_width = math.asin(0.02 / distance)  # the post's angular half-width
    assert across == pytest.approx((distance * half_width) ** 2 / 3.0, rel=1e-6)
    assert along > 0.012**2 + 0.03**2 / 3.0


def test_silhouette_cut_by_the_field_of_view_is_dropped():
    # A post straddling the first beam (at -135°) would have a biased bearing.
    angle = Scanner().angles[0]
    centre = np.array([[3.0 * math.cos(angle), 3.0 * math.sin(angle)]])
    assert len(extract_reflectors([ray_trace(np.zeros(3), *world(centre))], EXACT)[0]) == 0
    inside = np.array([[3.0 * math.cos(angle + 0.1), 3.0 * math.sin(angle + 0.1)]])
    assert len(extract_reflectors([ray_trace(np.zeros(3), *world(inside))], EXACT)[0]) == 1


def test_silhouette_hidden_by_a_nearer_object_is_dropped():
    # A trunk at 2 m covering half of a post at 4 m.
    centres = np.array([[4.0, 0.0], [2.0, 0.04]])
    radii = np.array([0.05, 0.04])
    inten = np.array([3000.0, 400.0])
    assert len(extract_reflectors([ray_trace(np.zeros(3), centres, radii, inten)], EXACT)[0]) == 0


def test_scan_without_intensities_is_a_clear_error():
    scan = LaserScanSample(0.0, "laser", -1.0, 0.01, 0.1, 20.0, np.full(201, 5.0), np.zeros(0))
    with pytest.raises(InputError, match="intensities") as info:
        extract_reflectors([scan])
    assert info.value.field == "intensities"


def test_out_of_range_and_non_finite_beams_are_ignored():
    ranges = np.array([np.nan, 0.01, 3.0, 3.0, 25.0, np.inf])
    scan = LaserScanSample(0.0, "laser", 0.0, 0.001, 0.05, 20.0, ranges, np.full(6, 5000.0))
    (refl,) = extract_reflectors([scan])
    assert refl.beam_counts.tolist() == [2]
