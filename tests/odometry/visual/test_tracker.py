"""Frame-to-map tracking on the rendered corridor: accuracy against the true poses, and the
defined behaviour on dark, depth-less and teleported frames (flagged, never a silent jump)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.odometry.visual.scene import CAMERA, Corridor, drive_poses, texture
from vinenav.odometry.visual.options import FeatureType, VoOptions
from vinenav.odometry.visual.tracker import FrameToMapTracker, TrackStatus

N = 45


@pytest.fixture(scope="module")
def corridor():
    stamps, poses = drive_poses(N)
    scene = Corridor(texture())
    frames = [scene.render(p, float(s)) for p, s in zip(poses, stamps, strict=True)]
    truth = np.linalg.inv(poses[0]) @ poses
    return frames, truth


def _errors(results, truth):
    est = np.stack([r.T_odom_cam for r in results])
    trans = np.linalg.norm(est[:, :3, 3] - truth[:, :3, 3], axis=1)
    rot = Rotation.from_matrix(np.swapaxes(est[:, :3, :3], 1, 2) @ truth[:, :3, :3]).magnitude()
    return trans, rot


def test_tracks_the_corridor_drive_within_one_percent(corridor):
    frames, truth = corridor
    tracker = FrameToMapTracker(CAMERA)
    results = [tracker.track(f) for f in frames]
    assert results[0].status is TrackStatus.INITIALISED
    assert all(r.status is TrackStatus.TRACKED for r in results[1:])
    trans, rot = _errors(results, truth)
    path = np.sum(np.linalg.norm(np.diff(truth[:, :3, 3], axis=0), axis=1))
    assert path > 1.7
    assert trans.max() < 0.01 * path * 2.0 and trans[-1] < 0.01 * path  # ≤ 1 % at the end
    assert np.rad2deg(rot.max()) < 0.5
    cov = np.stack([r.covariance for r in results[1:]])
    assert np.all(np.diagonal(cov, axis1=1, axis2=2) > 0) and cov.max() < 1e-2
    assert sum(r.keyframe for r in results) >= 3
    assert all(r.n_inliers >= 20 for r in results[1:])


@pytest.mark.parametrize("kind", [FeatureType.ORB, FeatureType.SIFT])
def test_other_feature_types_track_too(corridor, kind):
    frames, truth = corridor
    tracker = FrameToMapTracker(CAMERA, VoOptions(features=kind))
    results = [tracker.track(f) for f in frames[:20]]
    assert sum(r.status is TrackStatus.LOST for r in results) <= 1
    trans, _ = _errors(results, truth[:20])
    assert trans.max() < 0.05


def test_dark_and_depthless_frames_are_lost_flagged_and_held(corridor):
    frames, truth = corridor
    spoilt = list(frames)
    spoilt[15] = dataclasses.replace(frames[15], gray=np.zeros_like(frames[15].gray))
    spoilt[25] = dataclasses.replace(frames[25], depth_m=np.zeros_like(frames[25].depth_m))
    tracker = FrameToMapTracker(CAMERA)
    results = [tracker.track(f) for f in spoilt]
    for k in (15, 25):
        r = results[k]
        assert r.status is TrackStatus.LOST and r.reason == "few features"
        np.testing.assert_array_equal(r.T_odom_cam, results[k - 1].T_odom_cam)
        np.testing.assert_array_equal(r.covariance, np.eye(6) * 9999.0)
        assert not r.reinitialised  # nothing to build a map from: the old map is kept
    assert sum(r.status is TrackStatus.LOST for r in results) == 2
    trans, _ = _errors(results, truth)
    assert trans[-1] < 0.04


def test_teleport_is_lost_then_reinitialised_without_a_jump(corridor):
    frames, _ = corridor
    stamps, poses = drive_poses(N)
    scene = Corridor(texture())
    far = poses[30].copy()
    far[:3, 3] += [0.0, 0.0, 6.0]  # six metres further down the corridor
    jumped = [*frames[:30], *(scene.render(far @ np.linalg.inv(poses[30]) @ p, float(s))
                              for p, s in zip(poses[30:], stamps[30:], strict=True))]  # fmt: skip
    tracker = FrameToMapTracker(CAMERA)
    results = [tracker.track(f) for f in jumped]
    lost = results[30]
    assert lost.status is TrackStatus.LOST and lost.reinitialised
    assert lost.covariance[0, 0] == 9999.0
    steps = np.linalg.norm(np.diff([r.T_odom_cam[:3, 3] for r in results], axis=0), axis=1)
    assert steps.max() < 0.1  # true steps are 4 cm; the teleport is not followed
    assert all(r.status is TrackStatus.TRACKED for r in results[31:])


def test_results_are_new_objects(corridor):
    frames, _ = corridor
    tracker = FrameToMapTracker(CAMERA)
    first = tracker.track(frames[0])
    frozen = first.T_odom_cam.copy()
    for f in frames[1:6]:
        tracker.track(f)
    np.testing.assert_array_equal(first.T_odom_cam, frozen)


def test_readout_estimated_on_a_global_shutter_stays_near_zero(corridor):
    frames, truth = corridor
    tracker = FrameToMapTracker(CAMERA, VoOptions(estimate_readout=True))
    results = [tracker.track(f) for f in frames]
    assert all(r.status is TrackStatus.TRACKED for r in results[1:])
    assert results[-1].readout < 0.1
    trans, _rot = _errors(results, truth)
    assert trans[-1] < 0.01
