"""Camera model, guided matching and registration covariance: numbers against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vinenav.errors import InputError
from vinenav.odometry.visual.camera import PinholeCamera
from vinenav.odometry.visual.covariance import covariance_in_body, registration_covariance
from vinenav.odometry.visual.matching import (
    descriptor_distances,
    guided_matches,
    sorted_triples,
    window_pairs,
)
from vinenav.types import CameraInfoSample

TUM_CALIBRATED = PinholeCamera(
    517.3, 516.5, 318.6, 255.3, (0.2624, -0.9531, -0.0054, 0.0026, 1.1633)
)


@pytest.mark.parametrize("camera", [PinholeCamera(525, 525, 319.5, 239.5), TUM_CALIBRATED])
def test_pixels_and_normalised_coordinates_round_trip(camera):
    rng = np.random.default_rng(3)
    uv = rng.uniform([20, 20], [620, 460], (500, 2))
    back = camera.pixels_from_normalized(camera.normalized_from_pixels(uv))
    assert np.max(np.abs(back - uv)) < 1e-3


def test_projection_of_points_in_front_and_behind():
    camera = PinholeCamera(500, 400, 320, 240)
    pts = np.array([[0.0, 0.0, 2.0], [1.0, -0.5, 2.0], [0.0, 0.0, -1.0]])
    uv, front = camera.project(pts)
    assert front.tolist() == [True, True, False]
    np.testing.assert_allclose(uv[:2], [[320, 240], [570, 140]])


def test_camera_from_camera_info_and_bad_intrinsics():
    k = np.array([[600.0, 0, 330], [0, 610.0, 250], [0, 0, 1]])
    info = CameraInfoSample(0.0, "cam", 640, 480, k, np.array([0.1, 0, 0, 0, 0]))
    cam = PinholeCamera.from_camera_info(info)
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (600.0, 610.0, 330.0, 250.0)
    assert cam.is_distorted
    with pytest.raises(InputError, match="intrinsics"):
        PinholeCamera(0.0, 500, 320, 240)


def test_window_pairs_equal_brute_force():
    rng = np.random.default_rng(11)
    for _ in range(5):
        a = rng.uniform(0, 640, (rng.integers(1, 300), 2))
        b = rng.uniform(0, 640, (rng.integers(1, 600), 2))
        q, t = window_pairs(a, b, 40.0)
        brute = np.argwhere(np.linalg.norm(a[:, None] - b[None], axis=2) <= 40.0)
        assert set(zip(q.tolist(), t.tolist(), strict=True)) == set(map(tuple, brute.tolist()))


def test_hamming_distances_count_differing_bits():
    a = np.zeros((2, 32), np.uint8)
    b = a.copy()
    b[0, 0] = 0b1011
    b[1, :] = 255
    assert descriptor_distances(a, b, binary=True).tolist() == [3.0, 256.0]


def test_guided_matching_finds_true_pairs_and_rejects_ambiguous_ones():
    rng = np.random.default_rng(5)
    n = 200
    desc = rng.integers(0, 256, (n, 32), dtype=np.uint8)
    uv = rng.uniform(0, 640, (n, 2))
    # Keypoints: the map points seen 3 px away, descriptors with a few flipped bits.
    noisy = desc.copy()
    noisy[:, 0] ^= 0b111
    feature_uv = uv + 3.0
    # An impostor (same descriptor) beside point 0 makes it ambiguous for the NNDR test.
    map_desc = np.vstack((desc, desc[:1]))
    map_uv = np.vstack((uv, uv[:1] + 1.0))
    rows = np.arange(n + 1)
    m = guided_matches(
        feature_uv, noisy, map_uv, rows, map_desc,
        binary=True, window_px=40.0, nndr=0.8, max_distance=80.0,
    )  # fmt: skip
    assert 0 not in m.feature_rows
    assert len(m) == n - 1
    np.testing.assert_array_equal(m.feature_rows, m.map_rows)
    assert np.unique(m.map_rows).size == len(m)


@pytest.mark.parametrize("scale", [1, 2**40])
def test_sorted_triples_sort_lexicographically_packed_or_not(scale):
    rng = np.random.default_rng(8)
    a, b, c = (rng.integers(0, 50, 3000) * scale for _ in range(3))
    got = sorted_triples(a, b, c)
    expected = sorted(zip(a.tolist(), b.tolist(), c.tolist(), strict=True))
    assert list(zip(*(g.tolist() for g in got), strict=True)) == expected


@pytest.mark.parametrize("width", [32, 61, 64])
def test_hamming_distances_equal_bit_counts(width):
    rng = np.random.default_rng(width)
    a = rng.integers(0, 256, (500, width), dtype=np.uint8)
    b = rng.integers(0, 256, (500, width), dtype=np.uint8)
    expected = np.unpackbits(a ^ b, axis=1).sum(axis=1)
    np.testing.assert_array_equal(descriptor_distances(a, b, binary=True), expected)


def _oracle_distance(a: np.ndarray, b: np.ndarray, binary: bool) -> float:
    """Hamming bits by unpacking, or L2 in double precision."""
    if binary:
        return float(np.unpackbits(a ^ b).sum())
    return float(np.linalg.norm(a.astype(np.float64) - b.astype(np.float64)))


@pytest.mark.parametrize("binary", [True, False])
def test_guided_matching_equals_a_plain_loop(binary):
    rng = np.random.default_rng(11 if binary else 12)
    n_feat, n_map = 150, 260
    feature_uv = rng.uniform(0, 200, (n_feat, 2))
    map_uv = rng.uniform(0, 200, (n_map, 2))
    if binary:
        f_desc = rng.integers(0, 256, (n_feat, 32), dtype=np.uint8)
        m_desc = rng.integers(0, 256, (n_map, 32), dtype=np.uint8)
        m_desc[:100] = f_desc[:100] ^ rng.integers(0, 2, (100, 32), dtype=np.uint8)
    else:
        f_desc = rng.normal(0, 1, (n_feat, 128)).astype(np.float32)
        m_desc = rng.normal(0, 1, (n_map, 128)).astype(np.float32)
        m_desc[:100] = f_desc[:100] + rng.normal(0, 0.2, (100, 128)).astype(np.float32)
    map_uv[:100] = feature_uv[:100] + rng.normal(0, 5, (100, 2))
    rows = rng.permutation(n_map)  # candidate i is map row rows[i]
    m_desc_rows = np.empty_like(m_desc)
    m_desc_rows[rows] = m_desc
    got = guided_matches(
        feature_uv, f_desc, map_uv, rows, m_desc_rows,
        binary=binary, window_px=25.0, nndr=0.8, max_distance=80.0 if binary else None,
    )  # fmt: skip
    expected: dict[int, tuple[int, float]] = {}
    for i in range(n_feat):
        cands = [
            (_oracle_distance(f_desc[i], m_desc[j], binary), j)
            for j in range(n_map)
            if np.hypot(*(feature_uv[i] - map_uv[j])) <= 25.0
        ]
        cands.sort()
        if not cands:
            continue
        second = cands[1][0] if len(cands) > 1 else np.inf
        best, j = cands[0]
        passes = best < 0.8 * second and (not binary or best <= 80.0)
        if passes and (rows[j] not in expected or best < expected[rows[j]][1]):
            expected[rows[j]] = (i, best)
    assert len(got) == len(expected) > 50
    for f, m, d in zip(got.feature_rows, got.map_rows, got.distances, strict=True):
        assert expected[int(m)][0] == f
        assert d == pytest.approx(expected[int(m)][1], rel=1e-6)


def test_mad_covariance_matches_gaussian_noise():
    rng = np.random.default_rng(2)
    sigma = 0.01
    pts = rng.uniform([-1, -1, 1], [1, 1, 3], (4000, 3))
    noise = rng.normal(0.0, sigma, pts.shape)
    cov = registration_covariance(pts, pts + noise, 1e-9, 9999.0)
    # ‖n‖ of 3-D Gaussian noise has median ≈ 1.538 σ, so σ̂² ≈ (1.4826 · 1.538 σ)².
    expected = (1.4826 * 1.5382 * sigma) ** 2
    assert cov[0, 0] == pytest.approx(expected, rel=0.05)
    assert np.all(np.diag(cov)[3:] > 0) and np.count_nonzero(cov - np.diag(np.diag(cov))) == 0
    few = registration_covariance(pts[:2], pts[:2], 1e-9, 9999.0)
    np.testing.assert_array_equal(few, np.eye(6) * 9999.0)


def test_covariance_rotation_to_the_body_keeps_isotropic_blocks():
    cov = np.diag([4.0, 4.0, 4.0, 1.0, 1.0, 1.0])
    R = Rotation.from_rotvec([0.3, -1.2, 0.4]).as_matrix()
    np.testing.assert_allclose(covariance_in_body(cov, R), cov, atol=1e-12)
    aniso = np.diag([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    out = covariance_in_body(aniso, R)
    assert np.trace(out[:3, :3]) == pytest.approx(6.0)
    np.testing.assert_allclose(out[:3, :3], R @ aniso[:3, :3] @ R.T)
