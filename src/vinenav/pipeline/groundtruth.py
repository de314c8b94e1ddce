"""``vinenav groundtruth``: the pose of ``base_link`` in the map frame from a LiDAR and reflectors.

Reads the ``sensor_msgs/LaserScan`` topic of a bag in chunks, finds the reflectors
(:mod:`vinenav.groundtruth.reflectors`), takes the scanner's mount ``base_link → laser`` from
``/tf_static``, and either localizes every scan against the landmark map (``lsq``, the default:
``--landmarks``, else ``BAG/landmarks.csv``, else mapped on the fly; with a map the scanner's
common range offset is estimated and removed; optionally smoothed with the wheel odometry) or
integrates the thesis' published steps (``thesis``). Writes a TUM trajectory and/or a rosbag2
(MCAP) of ``geometry_msgs/PoseWithCovarianceStamped``; returns counts, gaps and the map's fit.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vinenav import interrupts
from vinenav.errors import InputError
from vinenav.geometry import yaws_from_quats_xyzw
from vinenav.groundtruth.landmark_map import LandmarkMap
from vinenav.groundtruth.map_check import MapFit, check_map_fit
from vinenav.groundtruth.mount import scanner_mount
from vinenav.groundtruth.planar_poses import PlanarPoses, gaps
from vinenav.groundtruth.range_offset import estimate_range_offset
from vinenav.groundtruth.reflectors import (
    ReflectorOptions,
    ScanReflectors,
    extract_reflectors,
    with_range_offset,
)
from vinenav.groundtruth.scan_localizer import ScanPoses, localize_scans, relocalize
from vinenav.groundtruth.smoothing import odometry_motions, smooth_poses
from vinenav.groundtruth.thesis_method import THESIS_ASSUMPTIONS, thesis_trajectory
from vinenav.groundtruth.tracking import LocalizerOptions
from vinenav.io.landmarks import LandmarkTable, landmarks_text, read_landmarks
from vinenav.io.rosbag.read import (
    list_topics,
    read_bag_metadata,
    read_samples,
    read_static_transforms,
)
from vinenav.io.rosbag.write import BagWriter
from vinenav.io.trajectories import write_tum
from vinenav.odometry.geodesy import enu_from_geodetic
from vinenav.output_files import Output, bag_kind, check_outputs
from vinenav.recording import FRAMES, LANDMARKS_FILE, LIDAR_POSE_TOPIC, SIM_TOPICS
from vinenav.types import (
    JointStateSample,
    LaserScanSample,
    NavSatFixSample,
    OdometrySample,
    PoseSample,
    StaticTransform,
    Trajectory,
)

Array = NDArray[np.float64]
CHUNK_SCANS = 2000
DEFAULT_RADIUS_M = 0.05
MIN_OFFSET_SCANS = 20
_PRIOR_WINDOW_S = 5.0


class GroundTruthMethod(StrEnum):
    """``lsq``: landmark map + weighted least squares; ``thesis``: the published method."""

    LSQ = "lsq"
    THESIS = "thesis"


@dataclass(frozen=True)
class GroundTruthRequest:
    """What to compute and where to write it.

    Attributes:
        bag: a ROS 1 or ROS 2 bag with the scans and ``/tf_static``.
        method: ``lsq`` or ``thesis``.
        landmarks_path: the map CSV (default ``BAG/landmarks.csv`` if present, else on the fly).
        intensity_threshold: reflective beams have intensity strictly above it.
        scan_topic: the ``sensor_msgs/LaserScan`` topic.
        base_frame: the robot's body frame.
        radius_m: landmark radius (default: the map's, or 0.05 m when mapping on the fly).
        initial_pose: rough ``x, y, yaw`` (m, m, rad) at the start in the map frame, to choose
            among hypotheses a symmetric layout cannot tell apart.
        gnss_topic: ``sensor_msgs/NavSatFix`` giving that rough start when ``initial_pose`` is
            not given (with the datum ``datum_lat_deg``, ``datum_lon_deg``, ``datum_alt_m`` of
            the bag's metadata); skipped when absent.
        range_offset: estimate the scanner's common range offset (with a map) and remove it.
        tilt_sigma_rad: the robot's unmeasured roll/pitch on the terrain, 1σ: the scanner, mounted
            above ``base_link``, sways by its height × this; added to the pose covariances.
        smooth: smooth the ``lsq`` poses with odometry (``odometry_topic``, else the wheel
            odometry of ``joint_states_topic``); gaps stay gaps.
        odometry_topic: a ``nav_msgs/Odometry`` topic for the smoothing.
        joint_states_topic: the wheel ``sensor_msgs/JointState`` topic for the smoothing.
        odometry_sigma_m_per_sqrt_m: odometry position error per √m travelled.
        odometry_yaw_sigma_rad_per_sqrt_m: odometry heading error per √(m + rad).
        tum_path: write the trajectory as TUM here.
        out_bag: write ``out_topic`` (PoseWithCovarianceStamped) to this new rosbag2 directory.
        overwrite: replace existing outputs (see :mod:`vinenav.output_files`).
        static_transforms: ``T_parent_child`` given by the user (they win over ``/tf_static``).
    """

    bag: Path
    method: GroundTruthMethod = GroundTruthMethod.LSQ
    landmarks_path: Path | None = None
    intensity_threshold: float = 1500.0
    scan_topic: str = SIM_TOPICS.scan
    base_frame: str = FRAMES.base_link
    radius_m: float | None = None
    initial_pose: tuple[float, float, float] | None = None
    gnss_topic: str = SIM_TOPICS.gnss
    range_offset: bool = True
    tilt_sigma_rad: float = math.radians(1.0)
    smooth: bool = False
    odometry_topic: str | None = None
    joint_states_topic: str = SIM_TOPICS.joint_states
    odometry_sigma_m_per_sqrt_m: float = 0.02
    odometry_yaw_sigma_rad_per_sqrt_m: float = 0.02
    tum_path: Path | None = None
    out_bag: Path | None = None
    out_topic: str = LIDAR_POSE_TOPIC
    overwrite: bool = False
    static_transforms: tuple[StaticTransform, ...] = ()

    def outputs(self) -> list[Output]:
        """The files this request writes."""
        return [
            Output("--tum", self.tum_path),
            Output("--out-bag", self.out_bag, kind=bag_kind("groundtruth")),
        ]


@dataclass(frozen=True, eq=False)
class GroundTruthOutcome:
    """The trajectory and what the run looked like.

    Attributes:
        trajectory: poses of ``base_link`` (z, roll, pitch = 0) at the scans that have one.
        method: the method used.
        map_source: where the landmark map came from.
        scans: scans read; ``scans_with_reflectors`` of them showed at least one.
        status_counts: scans per outcome (``ok``, ``too_few_landmarks``…).
        gaps: number of runs of scans without a pose between first and last pose.
        longest_gap_s: the longest such run, seconds.
        landmark_scans: landmark id → scans whose pose used it (``lsq``).
        rejected_associations: associations dropped by the χ² gate (``lsq``).
        map_fit: the map's fit (``lsq``), or ``None``.
        notes: warnings and facts for the user (priors, assumptions, misfits).
    """

    trajectory: Trajectory
    method: GroundTruthMethod
    map_source: str
    scans: int
    scans_with_reflectors: int
    status_counts: dict[str, int]
    gaps: int
    longest_gap_s: float
    landmark_scans: dict[str, int]
    rejected_associations: int
    map_fit: MapFit | None
    notes: list[str] = field(default_factory=list)
    tum_path: Path | None = None
    out_bag: Path | None = None


def run_groundtruth(
    request: GroundTruthRequest, on_progress: Callable[[int], None] | None = None
) -> GroundTruthOutcome:
    """Compute the ground truth of ``request.bag`` (see the module docstring).

    Raises:
        InputError: missing topic or transform, scans without intensities, no reflector at all,
            an unreadable map, a map that localizes no scan (with the diagnosis), or an output
            that exists (without ``overwrite``), is an input or cannot be written (checked first).
    """
    check_outputs(
        request.outputs(), [request.bag, request.landmarks_path], overwrite=request.overwrite
    )
    notes: list[str] = []
    landmarks, map_source = _landmark_map(request)
    radius = request.radius_m or (landmarks.typical_radius_m if landmarks else DEFAULT_RADIUS_M)
    if landmarks is None and request.radius_m is None:
        notes.append(f"landmark radius assumed {DEFAULT_RADIUS_M} m (give --radius)")
    gate = ReflectorOptions(intensity_threshold=request.intensity_threshold, radius_m=radius)
    reflectors, frame_id = _read_reflectors(request, gate, on_progress)
    try:
        mount, height = scanner_mount(
            [*read_static_transforms(request.bag), *request.static_transforms],
            request.base_frame,
            frame_id,
        )
    except InputError as exc:
        raise InputError(exc.reason, path=request.bag, field=exc.field) from exc
    options = LocalizerOptions(scanner_sway_sigma_m=abs(height) * request.tilt_sigma_rad)
    prior = _prior(request, landmarks, reflectors[0].stamp_s, notes)
    result = None
    if request.method is GroundTruthMethod.LSQ or landmarks is not None:
        result = _localize(request, reflectors, mount, landmarks, prior, radius, options, notes)
    map_fit = None
    if request.method is GroundTruthMethod.LSQ and result is not None:
        map_fit = check_map_fit(reflectors, result, result.landmarks)
        if map_fit.localized_scans == 0 and map_fit.candidate_scans and landmarks is not None:
            raise InputError(
                "the landmark map localizes no scan: " + "; ".join(map_fit.problems),
                path=request.landmarks_path or request.bag / LANDMARKS_FILE,
            )
        notes.extend(map_fit.problems)
        ok = result.ok
        out = PlanarPoses(result.stamps_s[ok], result.poses[ok], result.covs[ok],
                          "lidar_landmarks", result.landmarks.frame_id)  # fmt: skip
        if request.smooth and len(out.stamps_s) >= 2:
            out = _smoothed(request, out, notes)
        statuses = Counter(str(s) for s in result.status)
        has_pose = ok
    else:
        out, statuses = _thesis(reflectors, mount, result, notes)
        has_pose = np.isin(np.array([scan.stamp_s for scan in reflectors]), out.stamps_s)
    n_gaps, longest = gaps(np.array([scan.stamp_s for scan in reflectors]), has_pose)
    trajectory = out.trajectory()
    _write_outputs(request, out, trajectory, result if landmarks is None else None)
    return GroundTruthOutcome(
        trajectory=trajectory,
        method=request.method,
        map_source=map_source,
        scans=len(reflectors),
        scans_with_reflectors=sum(len(scan) > 0 for scan in reflectors),
        status_counts=dict(statuses),
        gaps=n_gaps,
        longest_gap_s=longest,
        landmark_scans=result.landmark_scans if result is not None else {},
        rejected_associations=result.rejected_associations if result is not None else 0,
        map_fit=map_fit,
        notes=notes,
        tum_path=request.tum_path,
        out_bag=request.out_bag,
    )


def _localize(
    request: GroundTruthRequest,
    reflectors: list[ScanReflectors],
    mount: Array,
    landmarks: LandmarkMap | None,
    prior: Array | None,
    radius: float,
    options: LocalizerOptions,
    notes: list[str],
) -> ScanPoses:
    """Least-squares poses; with a map, the scanner's common range offset is estimated from a
    first pass and removed before the second."""
    result = localize_scans(
        reflectors, mount, landmarks, options, prior_pose=prior, mapping_radius_m=radius
    )
    if landmarks is None or not request.range_offset:
        return result
    offset = estimate_range_offset(reflectors, result, mount)
    if offset is None or offset.scans < MIN_OFFSET_SCANS:
        notes.append(
            f"range offset not estimated: fewer than {MIN_OFFSET_SCANS} poses with redundant "
            "landmarks"
        )
        return result
    notes.append(
        f"common range offset {offset.offset_m * 1e3:+.1f} ± {offset.sigma_m * 1e3:.1f} mm "
        f"estimated over {offset.scans} poses and removed"
    )
    return relocalize(with_range_offset(reflectors, offset.offset_m), mount, result, options)


def _thesis(
    reflectors: list[ScanReflectors], mount: Array, result: ScanPoses | None, notes: list[str]
) -> tuple[PlanarPoses, Counter[str]]:
    """The published method, anchored at the first least-squares pose when there is a map."""
    start_index = int(np.argmax(result.ok)) if result is not None and result.ok.any() else None
    start = None if start_index is None or result is None else result.poses[start_index]
    thesis = thesis_trajectory(reflectors, mount, start, start_index=start_index or 0)
    notes.extend(f"thesis assumption: {text}" for text in THESIS_ASSUMPTIONS)
    notes.append(
        "thesis start: the first least-squares pose on the map"
        if start is not None
        else "thesis start: origin of a local frame (base_link at the first scan)"
    )
    if thesis.broken_at_s is not None:
        notes.append(f"thesis chain broken at {thesis.broken_at_s:.3f} s: no later position")
    ok = np.isfinite(thesis.poses[:, 0])
    counts = Counter({"ok": int(ok.sum()), "no_root": thesis.no_root,
                      "no_match": thesis.no_match})  # fmt: skip
    frame = FRAMES.map if start is not None else "thesis_start"
    return PlanarPoses(thesis.stamps_s[ok], thesis.poses[ok], None, "thesis", frame), counts


def _landmark_map(request: GroundTruthRequest) -> tuple[LandmarkMap | None, str]:
    path = request.landmarks_path
    if path is None and (request.bag / LANDMARKS_FILE).is_file():
        path = request.bag / LANDMARKS_FILE
    if path is not None:
        table = read_landmarks(path)
        if len(table) < 2:
            raise InputError(
                f"{len(table)} landmark(s): a pose needs at least two landmarks", path=path
            )
        return LandmarkMap.surveyed(table.ids, table.positions_xy, table.radii_m), str(path)
    return None, "mapped on the fly (frame: base_link at the first scan seeing two reflectors)"


def _read_reflectors(
    request: GroundTruthRequest,
    options: ReflectorOptions,
    on_progress: Callable[[int], None] | None,
) -> tuple[list[ScanReflectors], str]:
    """Reflectors of every scan (read and extracted in chunks) and the scanner frame."""
    out: list[ScanReflectors] = []
    chunk: list[LaserScanSample] = []
    max_intensity = -math.inf
    frame_id = ""

    def flush() -> None:
        nonlocal max_intensity
        try:
            out.extend(extract_reflectors(chunk, options))
        except InputError as exc:
            raise InputError(exc.reason, path=request.bag, field=request.scan_topic) from exc
        for scan in chunk:
            if len(scan.intensities):
                max_intensity = max(max_intensity, float(np.max(scan.intensities)))
        chunk.clear()
        if on_progress is not None:
            on_progress(len(out))

    for message in read_samples(request.bag, [request.scan_topic]):
        topic, sample = message.topic, message.sample
        if not isinstance(sample, LaserScanSample):
            raise InputError(
                f"expected sensor_msgs/LaserScan, got {type(sample).__name__}",
                path=request.bag,
                field=topic,
            )
        frame_id = frame_id or sample.frame_id
        chunk.append(sample)
        if len(chunk) >= CHUNK_SCANS:
            flush()
    flush()
    if not out:
        raise InputError("the topic holds no scan", path=request.bag, field=request.scan_topic)
    if not any(len(scan) for scan in out):
        raise InputError(
            f"no reflector in {len(out)} scans: no beam above intensity "
            f"{request.intensity_threshold:g} (highest seen {max_intensity:g}); "
            "lower --intensity or check the landmarks",
            path=request.bag,
            field=request.scan_topic,
        )
    return out, frame_id


def _prior(
    request: GroundTruthRequest, landmarks: LandmarkMap | None, t0: float, notes: list[str]
) -> Array | None:
    """A rough start pose: the user's, else the first GNSS fix in the map frame (no yaw)."""
    if request.initial_pose is not None:
        return np.array(request.initial_pose, dtype=np.float64)
    if landmarks is None or request.gnss_topic not in list_topics(request.bag):
        return None
    meta = read_bag_metadata(request.bag)
    try:
        lat, lon, alt = (float(meta[k]) for k in ("datum_lat_deg", "datum_lon_deg", "datum_alt_m"))
    except (KeyError, ValueError):
        return None
    for fix in (m.sample for m in read_samples(request.bag, [request.gnss_topic])):
        if not isinstance(fix, NavSatFixSample) or fix.status < 0:
            continue
        if fix.stamp_s > t0 + _PRIOR_WINDOW_S:
            break
        east, north, _ = enu_from_geodetic(
            fix.latitude_deg, fix.longitude_deg, fix.altitude_m, (lat, lon, alt)
        )
        notes.append(
            f"rough start from {request.gnss_topic} at {fix.stamp_s:.3f} s: "
            f"({float(east):.2f}, {float(north):.2f}) m, used only to resolve symmetric layouts"
        )
        return np.array([float(east), float(north), math.nan])
    return None


def _smoothed(request: GroundTruthRequest, poses: PlanarPoses, notes: list[str]) -> PlanarPoses:
    """The poses smoothed with the odometry's motions between them (gaps stay gaps)."""
    stamps, odom = _odometry(request)
    inside = (poses.stamps_s >= stamps[0]) & (poses.stamps_s <= stamps[-1])
    if inside.sum() < 2 or poses.covs is None:
        notes.append("not smoothed: the odometry does not span the poses")
        return poses
    motions, motion_covs = odometry_motions(
        poses.stamps_s[inside],
        stamps,
        odom,
        request.odometry_sigma_m_per_sqrt_m,
        request.odometry_yaw_sigma_rad_per_sqrt_m,
    )
    smoothed, covs = smooth_poses(poses.poses[inside], poses.covs[inside], motions, motion_covs)
    source = request.odometry_topic or f"wheel odometry of {request.joint_states_topic}"
    notes.append(f"smoothed with {source} ({int(inside.sum())} poses)")
    return PlanarPoses(poses.stamps_s[inside], smoothed, covs, poses.name, poses.frame_id)


def _odometry(request: GroundTruthRequest) -> tuple[Array, Array]:
    """Odometry stamps (M,) and planar poses (M, 3) from the odometry topic or the wheels."""
    if request.odometry_topic is not None:
        samples = [m.sample for m in read_samples(request.bag, [request.odometry_topic])]
        odom = [s for s in samples if isinstance(s, OdometrySample)]
    else:
        from vinenav.odometry.wheel import wheel_odometry_from_joint_states

        joints = [m.sample for m in read_samples(request.bag, [request.joint_states_topic])]
        odom = wheel_odometry_from_joint_states(
            s for s in joints if isinstance(s, JointStateSample)
        )
    if len(odom) < 2:
        raise InputError(
            "too few odometry messages to smooth with",
            path=request.bag,
            field=request.odometry_topic or request.joint_states_topic,
        )
    stamps = np.array([s.stamp_s for s in odom])
    yaw = yaws_from_quats_xyzw(np.array([s.quat_xyzw for s in odom]))
    planar = np.column_stack([[s.position_xyz[0] for s in odom],
                              [s.position_xyz[1] for s in odom], yaw])  # fmt: skip
    return stamps, planar


def _write_outputs(
    request: GroundTruthRequest,
    poses: PlanarPoses,
    trajectory: Trajectory,
    mapped: ScanPoses | None,
) -> None:
    """TUM file, pose bag (and the on-the-fly map beside the poses)."""
    with interrupts.deferred():
        _write_files(request, poses, trajectory, mapped)


def _write_files(
    request: GroundTruthRequest,
    poses: PlanarPoses,
    trajectory: Trajectory,
    mapped: ScanPoses | None,
) -> None:
    if request.tum_path is not None:
        write_tum(trajectory, request.tum_path, replace=request.overwrite)
    if request.out_bag is None:
        return
    covs = poses.covariances_6d()
    meta = {"source_bag": str(request.bag), "groundtruth_method": str(request.method)}
    bag = BagWriter(
        request.out_bag, metadata=meta, overwrite=request.overwrite, kind=bag_kind("groundtruth")
    )
    with bag as writer:
        for k in range(len(trajectory)):
            writer.write(
                request.out_topic,
                PoseSample(
                    stamp_s=float(poses.stamps_s[k]),
                    frame_id=trajectory.frame_id,
                    position_xyz=trajectory.positions_xyz[k],
                    quat_xyzw=trajectory.quats_xyzw[k],
                    pose_cov=covs[k],
                ),
            )
        if mapped is not None and mapped.mapped_on_the_fly:
            landmarks = mapped.landmarks
            table = LandmarkTable(landmarks.ids, landmarks.positions_xy, landmarks.radii_m)
            writer.add_file(LANDMARKS_FILE, landmarks_text(table))
