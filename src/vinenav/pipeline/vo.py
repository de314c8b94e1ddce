"""``vinenav vo``: RGB-D visual odometry of a bag or a TUM RGB-D folder, written as TUM and/or
``nav_msgs/Odometry`` (with covariance) in a rosbag2 MCAP folder.

The tracker estimates ``T_odom_cam`` of the camera's optical frame (the odometry frame is the
first camera pose). The output is the body's motion through the mounting transform
``T_base_cam``: ``T_odom_base[k] = T_base_cam · T_odom_cam[k] · T_base_cam⁻¹``, so that
``odom`` coincides with the first ``base_link`` pose (REP-105). Bags take ``T_base_cam`` from
``/tf_static``; TUM folders use the identity (the optical frame's own trajectory).
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vinenav import interrupts
from vinenav.errors import InputError
from vinenav.fusion.frames import TransformTree
from vinenav.io import tum_rgbd
from vinenav.io.rosbag.read import list_topics, read_samples, read_static_transforms
from vinenav.io.rosbag.write import BagWriter
from vinenav.io.trajectories import write_tum
from vinenav.odometry.visual.body_odometry import BodyOdometry
from vinenav.odometry.visual.camera import PinholeCamera
from vinenav.odometry.visual.inputs import (
    FrameChecker,
    RgbdFrame,
    StampPairer,
    depth_m_from_image,
    gray_from_image,
)
from vinenav.odometry.visual.options import VoOptions
from vinenav.odometry.visual.tracker import FrameToMapTracker, TrackResult, TrackStatus
from vinenav.output_files import Output, bag_kind, check_outputs
from vinenav.recording import FRAMES, SIM_TOPICS, VO_ODOM_TOPIC
from vinenav.types import CameraInfoSample, ImageSample, OdometrySample, StaticTransform, Trajectory

Array = NDArray[np.float64]
Progress = Callable[[int, int | None], None]
TUM_RGBD_INTRINSICS = (525.0, 525.0, 319.5, 239.5)
TIMING_PERCENTILES = (50, 90, 95, 99)


@dataclass(frozen=True)
class VoTopics:
    """Topics of a bag's camera and of the odometry written."""

    colour: str = SIM_TOPICS.colour
    depth: str = SIM_TOPICS.depth
    camera_info: str = SIM_TOPICS.camera_info
    odometry: str = VO_ODOM_TOPIC


@dataclass(frozen=True)
class VoRequest:
    """What to run visual odometry on, and where to write.

    Attributes:
        input_path: a ROS bag (ROS 1 file, ROS 2 directory or storage file) or a TUM RGB-D folder.
        options: tracker settings.
        camera: ``fx fy cx cy`` (pixels) overriding CameraInfo; required without CameraInfo.
            TUM folders default to 525, 525, 319.5, 239.5 (the registered-depth defaults).
        distortion: plumb-bob ``k1 k2 t1 t2 k3`` going with ``camera``.
        topics: bag topics read and the odometry topic written.
        tum_path: TUM file of the base_link poses (not written when ``None``).
        out_bag: rosbag2 MCAP folder for ``nav_msgs/Odometry`` (not written when ``None``).
        association: TUM association file (default: found in the folder or computed).
        depth_factor: TUM depth PNG counts per metre.
        max_pair_diff_s: largest colour/depth stamp difference of a frame, seconds.
        base_frame, odom_frame, camera_frame: frame names of the output and of the mount lookup.
        max_frames: stop after this many frames (all when ``None``).
        overwrite: replace existing outputs (see :mod:`vinenav.output_files`).
        static_transforms: ``T_parent_child`` given by the user (they win over ``/tf_static``).
    """

    input_path: Path
    options: VoOptions = field(default_factory=VoOptions)
    camera: tuple[float, float, float, float] | None = None
    distortion: tuple[float, ...] = ()
    topics: VoTopics = field(default_factory=VoTopics)
    tum_path: Path | None = None
    out_bag: Path | None = None
    association: Path | None = None
    depth_factor: float = tum_rgbd.TUM_DEPTH_FACTOR
    max_pair_diff_s: float = 0.02
    base_frame: str = FRAMES.base_link
    odom_frame: str = FRAMES.odom
    camera_frame: str = ""
    max_frames: int | None = None
    overwrite: bool = False
    static_transforms: tuple[StaticTransform, ...] = ()

    def outputs(self) -> list[Output]:
        """The files this request writes."""
        return [
            Output("--tum", self.tum_path),
            Output("--out-bag", self.out_bag, kind=bag_kind("vo")),
        ]


@dataclass(frozen=True)
class VoStats:
    """Summary of a run: counts, timing percentiles (ms) and inliers."""

    frames: int
    tracked: int
    lost: int
    reinitialised: int
    keyframes: int
    input_counts: dict[str, int]
    lost_reasons: dict[str, int]
    timing_ms: dict[str, dict[str, float]]
    inliers: dict[str, float]
    wall_s: float


@dataclass(frozen=True)
class VoOutcome:
    """The base_link trajectory, the per-frame results and the statistics."""

    trajectory: Trajectory
    results: list[TrackResult]
    odometry: list[OdometrySample]
    stats: VoStats
    camera: PinholeCamera
    T_base_cam: Array
    warnings: list[str]
    tum_path: Path | None = None
    out_bag: Path | None = None
    notes: list[str] = field(default_factory=list)
    interrupted: bool = False


def is_tum_folder(path: Path) -> bool:
    """Whether ``path`` is a TUM RGB-D folder (``rgb.txt`` or an association file inside)."""
    if not path.is_dir():
        return False
    names = ("rgb.txt", *tum_rgbd.ASSOCIATION_NAMES)
    return any((path / n).is_file() for n in names)


def _tum_frames(request: VoRequest, checker: FrameChecker) -> Iterator[RgbdFrame]:
    for entry in tum_rgbd.read_folder(request.input_path, request.association):
        rgb = tum_rgbd.read_rgb(entry)
        depth = tum_rgbd.read_depth(entry, request.depth_factor)
        gray = gray_from_image(rgb, str(entry.rgb_path))
        depth_m = None if depth is None else depth_m_from_image(depth, str(entry.depth_path))
        frame = checker.frame(rgb.stamp_s, gray, depth_m)
        if frame is not None:
            yield frame


class _BagCamera:
    """The CameraInfo and the colour frame id of a bag as it streams by (first message wins)."""

    def __init__(self) -> None:
        self.info: CameraInfoSample | None = None
        self.frame_id = ""


def _bag_frames(request: VoRequest, checker: FrameChecker, seen: _BagCamera) -> Iterator[RgbdFrame]:
    bag, topics = request.input_path, request.topics
    available = list_topics(bag)
    wanted = [topics.colour, topics.depth]
    if request.camera is None:
        if topics.camera_info not in available:
            raise InputError(
                f"the bag has no CameraInfo topic '{topics.camera_info}'; give the intrinsics "
                "with --camera FX FY CX CY (or the topic with --info-topic)",
                path=bag,
                field=topics.camera_info,
            )
        wanted.append(topics.camera_info)
    pairer = StampPairer(request.max_pair_diff_s)

    def frames_of(pairs: list[tuple[ImageSample, ImageSample | None]]) -> Iterator[RgbdFrame]:
        for colour, depth in pairs:
            gray = gray_from_image(colour, topics.colour)
            depth_m = None if depth is None else depth_m_from_image(depth, topics.depth)
            if request.camera is None and seen.info is None:
                checker.counts["before_camera_info"] += 1
                continue
            frame = checker.frame(colour.stamp_s, gray, depth_m)
            if frame is not None:
                yield frame

    for message in read_samples(bag, wanted):
        topic, sample = message.topic, message.sample
        if topic == topics.camera_info and isinstance(sample, CameraInfoSample):
            if seen.info is None:
                seen.info = sample
        elif topic == topics.colour and isinstance(sample, ImageSample):
            seen.frame_id = seen.frame_id or sample.frame_id
            yield from frames_of(pairer.push_colour(sample))
        elif topic == topics.depth and isinstance(sample, ImageSample):
            yield from frames_of(pairer.push_depth(sample))
    yield from frames_of(pairer.finish())


def _camera(request: VoRequest, info: CameraInfoSample | None, is_tum: bool) -> PinholeCamera:
    if request.camera is not None:
        return PinholeCamera(*request.camera, distortion=tuple(request.distortion))
    if info is not None:
        return PinholeCamera.from_camera_info(info)
    if is_tum:
        return PinholeCamera(*TUM_RGBD_INTRINSICS)
    raise InputError(
        "no CameraInfo message arrived before the images; give the intrinsics with --camera",
        path=request.input_path,
        field=request.topics.camera_info,
    )


def camera_mount(
    transforms: list[StaticTransform], base_frame: str, camera_frame: str, warnings: list[str]
) -> Array:
    """``T_base_cam`` from static transforms ``T_parent_child`` (later ones win), the identity
    with a warning appended when they hold no chain ``base_frame -> camera_frame``."""
    found = TransformTree(transforms).lookup(base_frame, camera_frame)
    if found is None:
        warnings.append(
            f"no /tf_static chain {base_frame} -> {camera_frame}: the camera's own "
            "motion is written (identity mount)"
        )
        return np.eye(4)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = found.R, found.t
    return T


def _mount(request: VoRequest, camera_frame: str, warnings: list[str]) -> Array:
    """``T_base_cam`` from the bag's ``/tf_static`` and the given transforms."""
    recorded = read_static_transforms(request.input_path)
    transforms = [*recorded, *request.static_transforms]
    return camera_mount(transforms, request.base_frame, camera_frame, warnings)


def odometry_samples(
    results: list[TrackResult],
    T_base_cam: Array,
    odom_frame: str,
    base_frame: str,
    unknown_variance: float = VoOptions().lost_variance,
) -> list[OdometrySample]:
    """``nav_msgs/Odometry`` of base_link per result (:class:`~vinenav.odometry.visual.
    body_odometry.BodyOdometry`, as the live node converts them)."""
    body = BodyOdometry(T_base_cam, odom_frame, base_frame, unknown_variance)
    return [body.convert(res) for res in results]


def _percentiles(values: list[float]) -> dict[str, float]:
    if not values:
        return {f"p{p}": math.nan for p in TIMING_PERCENTILES} | {"max": math.nan}
    arr = np.asarray(values)
    out = {f"p{p}": float(np.percentile(arr, p)) for p in TIMING_PERCENTILES}
    out["max"] = float(arr.max())
    return out


def summarise(results: list[TrackResult], counts: Counter[str], wall_s: float) -> VoStats:
    """Counts, per-stage timing percentiles and inlier statistics of a run."""
    stages = ("features", "matching", "pnp", "ba", "total")
    timing = {
        s: _percentiles([r.timings_ms[s] for r in results if s in r.timings_ms]) for s in stages
    }
    tracked = [r.n_inliers for r in results if r.status is TrackStatus.TRACKED]
    inliers = {
        "min": float(min(tracked)) if tracked else math.nan,
        "median": float(np.median(tracked)) if tracked else math.nan,
        "mean": float(np.mean(tracked)) if tracked else math.nan,
    }
    lost = [r for r in results if r.status is TrackStatus.LOST]
    return VoStats(
        frames=len(results),
        tracked=len(tracked),
        lost=len(lost),
        reinitialised=sum(r.reinitialised for r in results if r.frame_index > 0),
        keyframes=sum(r.keyframe for r in results),
        input_counts=dict(counts),
        lost_reasons=dict(Counter(r.reason for r in lost)),
        timing_ms=timing,
        inliers=inliers,
        wall_s=wall_s,
    )


def run_vo(request: VoRequest, on_progress: Progress | None = None) -> VoOutcome:
    """Track every frame of the input, convert to base_link and write the requested outputs.

    An interrupt (Ctrl-C, SIGTERM) stops the tracking: the frames tracked until then are written
    and the outcome says ``interrupted``.

    Raises:
        InputError: unreadable input, no CameraInfo and no ``camera``, an unsupported image
            encoding, no usable frame at all, or an output that exists (without ``overwrite``),
            is an input or cannot be written (checked before any frame is read).
    """
    start = time.perf_counter()
    path = request.input_path
    if not path.exists():
        raise InputError("no such bag or TUM RGB-D folder", path=path)
    check_outputs(request.outputs(), [path, request.association], overwrite=request.overwrite)
    is_tum = is_tum_folder(path)
    notes: list[str] = []
    if is_tum:
        found = tum_rgbd.association_file(path, request.association)
        notes.append(
            f"frames paired by {found}" + ("" if request.association else " (found in the folder)")
            if found is not None
            else "frames paired by nearest stamps of rgb.txt and depth.txt"
        )
    checker = FrameChecker()
    seen = _BagCamera()
    frames = _tum_frames(request, checker) if is_tum else _bag_frames(request, checker, seen)
    total = None
    if is_tum:
        total = len(tum_rgbd.read_folder(path, request.association))
        if request.max_frames is not None:
            total = min(total, request.max_frames)
    tracker: FrameToMapTracker | None = None
    results: list[TrackResult] = []
    stop = interrupts.StopEarly(lambda: bool(results))
    with stop:
        for frame in frames:
            if tracker is None:
                camera = _camera(request, seen.info, is_tum)
                tracker = FrameToMapTracker(camera, request.options)
            results.append(tracker.track(frame))
            if on_progress is not None:
                on_progress(len(results), total)
            if request.max_frames is not None and len(results) >= request.max_frames:
                break
    if tracker is None:
        raise InputError(
            f"no usable RGB-D frame (input counts: {dict(checker.counts) or 'no images'})",
            path=path,
        )
    warnings: list[str] = []
    camera_frame = request.camera_frame or seen.frame_id or FRAMES.camera_optical
    T_base_cam = np.eye(4) if is_tum else _mount(request, camera_frame, warnings)
    odometry = odometry_samples(
        results, T_base_cam, request.odom_frame, request.base_frame, request.options.lost_variance
    )
    trajectory = Trajectory(
        np.array([o.stamp_s for o in odometry]),
        np.array([o.position_xyz for o in odometry]),
        np.array([o.quat_xyzw for o in odometry]),
        name="vo",
        frame_id=request.odom_frame,
    )
    with interrupts.deferred():
        if request.tum_path is not None:
            write_tum(trajectory, request.tum_path, replace=request.overwrite)
        if request.out_bag is not None:
            with BagWriter(
                request.out_bag, overwrite=request.overwrite, kind=bag_kind("vo")
            ) as writer:
                for sample in odometry:
                    writer.write(request.topics.odometry, sample)
    stats = summarise(results, checker.counts, time.perf_counter() - start)
    return VoOutcome(
        trajectory,
        results,
        odometry,
        stats,
        tracker.camera,
        T_base_cam,
        warnings,
        request.tum_path,
        request.out_bag,
        notes,
        stop.interrupted,
    )
