"""``vinenav wheel-odom`` and ``vinenav gnss``: the odometry front-ends run over a recording.

Wheel: ``/wheel/joint_states`` of a bag → :class:`~vinenav.odometry.wheel.WheelOdometry` →
``/odometry/wheel`` (``nav_msgs/Odometry``, ``odom`` → ``base_link``) in a new rosbag2 MCAP
directory and/or a TUM file.

GNSS: ``/gps/fix`` (+ ``/imu/data`` and ``/tf_static``) of a bag, or an NMEA / RTKLIB log →
:class:`~vinenav.odometry.gnss.NavsatTransform` → ``/odometry/gps`` in the world frame; a log's
fixes are written to the output bag as ``/gps/fix`` too, so the bag replays like a recording;
with a bag of fused odometry, its poses are written back as ``/gps/filtered`` latitude/longitude.
The datum is, by precedence: ``--datum``, the navsat parameter file, the recording's metadata
(``datum_lat_deg``, ``datum_lon_deg``, ``datum_alt_m``, which ``vinenav simulate`` writes: then
the world frame is the simulator's ENU map frame), else the first good fix.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vinenav import interrupts
from vinenav.errors import InputError
from vinenav.io.gnss_fixes import LogStats
from vinenav.io.gnss_logs import read_gnss_log
from vinenav.io.rosbag.msgtypes import Sample
from vinenav.io.rosbag.read import (
    bag_time_range,
    describe_topics,
    list_topics,
    read_bag_metadata,
    read_samples,
    read_static_transforms,
)
from vinenav.io.rosbag.write import BagWriter
from vinenav.io.trajectories import write_tum
from vinenav.odometry.config_files import read_navsat_config, read_wheel_config
from vinenav.odometry.gnss import NavsatConfig, NavsatTransform
from vinenav.odometry.wheel import WheelOdometry, WheelOdometryConfig
from vinenav.output_files import Output, bag_kind, check_outputs
from vinenav.recording import (
    DATUM_KEYS,
    FILTERED_TOPIC,
    GNSS_FILTERED_TOPIC,
    GNSS_ODOM_TOPIC,
    SIM_TOPICS,
    WHEEL_ODOM_TOPIC,
)
from vinenav.types import (
    ImuSample,
    JointStateSample,
    NavSatFixSample,
    OdometrySample,
    StaticTransform,
    Trajectory,
)

Progress = Callable[[float, float], None]
BAG_SUFFIXES = (".bag", ".mcap", ".db3")


@dataclass(frozen=True)
class WheelOdomRequest:
    """Inputs and outputs of ``wheel-odom`` (topics overridable; config YAML optional)."""

    bag: Path
    out_bag: Path | None = None
    tum_path: Path | None = None
    config_path: Path | None = None
    joint_topic: str = SIM_TOPICS.joint_states
    out_topic: str = WHEEL_ODOM_TOPIC
    overwrite: bool = False

    def outputs(self) -> list[Output]:
        """The files this request writes."""
        return _outputs(self.tum_path, self.out_bag, "wheel-odom")


def _outputs(tum_path: Path | None, out_bag: Path | None, command: str) -> list[Output]:
    return [Output("--tum", tum_path), Output("--out-bag", out_bag, kind=bag_kind(command))]


@dataclass(frozen=True)
class WheelOdomOutcome:
    """What ``wheel-odom`` did: message counts, path length, turning, final pose."""

    messages: int
    published: int
    skipped: int
    distance_m: float
    turned_rad: float
    duration_s: float
    final_position: tuple[float, float, float] | None
    out_bag: Path | None
    tum_path: Path | None
    interrupted: bool = False


def _trajectory(samples: list[OdometrySample], name: str, frame_id: str) -> Trajectory:
    return Trajectory(
        np.array([s.stamp_s for s in samples]),
        np.array([s.position_xyz for s in samples]).reshape(-1, 3),
        np.array([s.quat_xyzw for s in samples]).reshape(-1, 4),
        name=name,
        frame_id=frame_id,
    )


def _progress_range(bag: Path) -> tuple[float, float]:
    start_s, end_s = bag_time_range([bag])
    return start_s, max(end_s - start_s, 0.0)


def run_wheel_odometry(
    request: WheelOdomRequest, on_progress: Progress | None = None
) -> WheelOdomOutcome:
    """Integrate the joint states of ``request.bag`` and write the odometry.

    An interrupt (Ctrl-C, SIGTERM) stops the reading; the odometry until then is written and the
    outcome says ``interrupted``.

    Raises:
        InputError: missing bag or topic, bad joint states, bad config, an output that exists
            (without ``overwrite``), is an input or cannot be written (checked first).
    """
    check_outputs(
        request.outputs(), [request.bag, request.config_path], overwrite=request.overwrite
    )
    config = (
        read_wheel_config(request.config_path) if request.config_path else WheelOdometryConfig()
    )
    odometry = WheelOdometry(config)
    start_s, total = _progress_range(request.bag)
    published: list[OdometrySample] = []
    messages = 0
    stop = interrupts.StopEarly(lambda: bool(published))
    metadata = {"source": str(request.bag)}
    writer_of = _maybe_writer(request.out_bag, request.overwrite, metadata, "wheel-odom")
    with writer_of as writer, stop:
        for sample in (m.sample for m in read_samples(request.bag, [request.joint_topic])):
            if not isinstance(sample, JointStateSample):
                raise InputError(
                    f"expected sensor_msgs/JointState, got {type(sample).__name__}",
                    path=request.bag,
                    field=request.joint_topic,
                )
            messages += 1
            out = odometry.update(sample)
            if out is None:
                continue
            published.append(out)
            if writer is not None:
                writer.write(request.out_topic, out)
            if on_progress is not None and messages % 200 == 0:
                on_progress(sample.stamp_s - start_s, total)
    if on_progress is not None:
        on_progress(total, total)
    if request.tum_path is not None and published:
        traj = _trajectory(published, "wheel_odometry", config.frame_id)
        write_tum(traj, request.tum_path, replace=request.overwrite)
    last = published[-1] if published else None
    return WheelOdomOutcome(
        messages=messages,
        published=len(published),
        skipped=odometry.skipped,
        distance_m=odometry.distance_m,
        turned_rad=odometry.turned_rad,
        duration_s=published[-1].stamp_s - published[0].stamp_s if published else 0.0,
        final_position=None if last is None else _xyz(last.position_xyz),
        out_bag=request.out_bag,
        tum_path=request.tum_path if published else None,
        interrupted=stop.interrupted,
    )


def _xyz(values: np.ndarray) -> tuple[float, float, float]:
    return float(values[0]), float(values[1]), float(values[2])


class _NoWriter:
    """Stands in for a :class:`BagWriter` when no output bag is asked for."""

    def __enter__(self) -> None:
        return None

    def __exit__(self, *args: object) -> None:
        return None


def _maybe_writer(
    path: Path | None, overwrite: bool, metadata: dict[str, str], command: str
) -> BagWriter | _NoWriter:
    if path is None:
        return _NoWriter()
    return BagWriter(path, metadata=metadata, overwrite=overwrite, kind=bag_kind(command))


@dataclass(frozen=True)
class GnssRequest:
    """Inputs and outputs of ``gnss``.

    Attributes:
        source: a bag (NavSatFix topic) or an NMEA / RTKLIB ``.pos`` log.
        datum: (lat °, lon °, alt m) overriding every other datum.
        datum_yaw_rad: ENU heading of the world x axis with a given datum.
        params_path: navsat parameter YAML (robot_localization or vinenav names).
        fix_topic, imu_topic: input topics of a bag; the IMU is used when the bag has it.
        out_topic: topic of the odometry; ``log_fix_topic`` that of a log's fixes.
        use_bag_datum: take the datum from the recording's metadata when present.
        cartesian: ``local`` or ``utm`` (overrides the parameter file).
        reject_single: drop single (GGA quality 1) fixes.
        frame_id: antenna frame of a log's fixes.
        filtered_bag: a bag of filtered odometry (``vinenav fuse --out-bag``) in the GNSS world
            frame; its poses are written to the output bag as ``/gps/filtered`` NavSatFix, with
            the datum of this run (``navsat_transform``'s ``publish_filtered_gps``).
        static_transforms: ``T_parent_child`` given by the user (they win over ``/tf_static``):
            the antenna's lever arm, the IMU's mount.
    """

    source: Path
    datum: tuple[float, float, float] | None = None
    datum_yaw_rad: float | None = None
    params_path: Path | None = None
    tum_path: Path | None = None
    out_bag: Path | None = None
    fix_topic: str = SIM_TOPICS.gnss
    imu_topic: str = SIM_TOPICS.imu
    out_topic: str = GNSS_ODOM_TOPIC
    log_fix_topic: str = SIM_TOPICS.gnss
    use_bag_datum: bool = True
    cartesian: str | None = None
    reject_single: bool = False
    frame_id: str = "gps_link"
    overwrite: bool = False
    filtered_bag: Path | None = None
    filtered_topic: str = FILTERED_TOPIC
    filtered_out_topic: str = GNSS_FILTERED_TOPIC
    static_transforms: tuple[StaticTransform, ...] = ()

    def outputs(self) -> list[Output]:
        """The files this request writes."""
        return _outputs(self.tum_path, self.out_bag, "gnss")


@dataclass(frozen=True)
class GnssOutcome:
    """What ``gnss`` did: fixes by GGA quality, rejections by reason, distance, datum."""

    kind: str
    fixes: int
    published: int
    qualities: dict[int, int]
    rejected: dict[str, int]
    distance_m: float
    datum: tuple[float, float, float] | None
    datum_source: str
    warnings: list[str] = field(default_factory=list)
    log_stats: LogStats | None = None
    out_bag: Path | None = None
    tum_path: Path | None = None
    filtered_fixes: int = 0
    interrupted: bool = False


def is_bag(path: Path) -> bool:
    """A ROS 2 bag directory or a bag / storage file (by suffix)."""
    return path.is_dir() or path.suffix.lower() in BAG_SUFFIXES


def _metadata_datum(bag: Path) -> tuple[float, float, float] | None:
    meta = read_bag_metadata(bag) if bag.is_dir() else {}
    if not all(k in meta for k in DATUM_KEYS):
        return None
    try:
        lat, lon, alt = (float(meta[k]) for k in DATUM_KEYS)
    except ValueError:
        raise InputError("bag metadata datum is not numeric", path=bag, field="datum") from None
    return lat, lon, alt


def _navsat_config(request: GnssRequest) -> tuple[NavsatConfig, str]:
    config = read_navsat_config(request.params_path) if request.params_path else NavsatConfig()
    changes: dict[str, object] = {}
    source = "parameters" if config.datum is not None else "first fix"
    if request.datum is not None:
        changes["datum"], source = tuple(request.datum), "--datum"
    elif config.datum is None and request.use_bag_datum and is_bag(request.source):
        bag_datum = _metadata_datum(request.source)
        if bag_datum is not None:
            changes["datum"], source = bag_datum, "bag metadata"
    if request.datum_yaw_rad is not None:
        changes["datum_yaw_rad"] = request.datum_yaw_rad
    if request.cartesian is not None:
        changes["cartesian"] = request.cartesian
    if request.reject_single:
        changes["rejected_qualities"] = tuple(sorted({*config.rejected_qualities, 1}))
    return dataclasses.replace(config, **changes).check(), source  # type: ignore[arg-type]


def _bag_stream(request: GnssRequest) -> tuple[Iterator[Sample], bool, list[StaticTransform]]:
    types = list_topics(request.source)
    if request.fix_topic not in types:  # checked now: the stream is read lazily
        raise InputError(f"topic not in bag; its topics are: {describe_topics(types)}",
                         path=request.source, field=request.fix_topic)  # fmt: skip
    with_imu = request.imu_topic in types
    topics = [request.fix_topic] + ([request.imu_topic] if with_imu else [])
    stream = (m.sample for m in read_samples(request.source, topics))
    transforms = [*read_static_transforms(request.source), *request.static_transforms]
    return stream, with_imu, transforms


def run_gnss(request: GnssRequest, on_progress: Progress | None = None) -> GnssOutcome:
    """Convert the fixes of a bag or a receiver log into world-frame odometry and write it.

    An interrupt (Ctrl-C, SIGTERM) stops the reading; what was converted until then is written
    and the outcome says ``interrupted``.

    Raises:
        InputError: missing input or topic, no usable fix (a log without fixes, or all
            rejected), bad parameters or datum, an output that exists (without ``overwrite``),
            is an input or cannot be written (checked before any reading).
    """
    if not request.source.exists():
        raise InputError("no such file or directory", path=request.source)
    check_outputs(
        request.outputs(),
        [request.source, request.params_path, request.filtered_bag],
        overwrite=request.overwrite,
    )
    config, datum_source = _navsat_config(request)
    log_stats = None
    stream: Iterator[Sample]
    if is_bag(request.source):
        stream, with_imu, transforms = _bag_stream(request)
        kind = "bag"
        start_s, total = _progress_range(request.source)
    else:
        log = read_gnss_log(request.source, frame_id=request.frame_id)
        stream, with_imu, transforms = iter(log.fixes), False, []
        kind, log_stats = log.kind, log.stats
        start_s, total = log.fixes[0].stamp_s, log.fixes[-1].stamp_s - log.fixes[0].stamp_s
    navsat = NavsatTransform(config, transforms, imu_expected=with_imu)
    if not with_imu and config.datum is None:
        where = f"no IMU topic {request.imu_topic}" if kind == "bag" else "a log has no IMU"
        navsat.warnings.append(f"{where}: the world axes are ENU turned by declination and "
                               "offset, with the origin at the first fix")  # fmt: skip
    published: list[OdometrySample] = []
    fixes = 0
    metadata = {"source": str(request.source)}
    if navsat.datum is not None:
        metadata.update({k: repr(v) for k, v in zip(DATUM_KEYS, navsat.datum, strict=True)})
    stop = interrupts.StopEarly(lambda: bool(published))
    with _maybe_writer(request.out_bag, request.overwrite, metadata, "gnss") as writer:
        with stop:  # the check below stays inside the writer's block
            for sample in stream:
                if isinstance(sample, ImuSample):
                    navsat.feed_imu(sample)
                    continue
                if not isinstance(sample, NavSatFixSample):
                    raise InputError(
                        f"expected sensor_msgs/NavSatFix, got {type(sample).__name__}",
                        path=request.source,
                        field=request.fix_topic,
                    )
                fixes += 1
                if writer is not None and kind != "bag":
                    writer.write(request.log_fix_topic, sample)
                out = navsat.update(sample)
                if out is not None:
                    published.append(out)
                    if writer is not None:
                        writer.write(request.out_topic, out)
                if on_progress is not None and fixes % 100 == 0:
                    on_progress(sample.stamp_s - start_s, total)
        if not published:  # raised inside the writer's block: no bag is left behind
            counts = sorted(navsat.counts.items())
            reasons = ", ".join(f"{n} {k.replace('_', ' ')}" for k, n in counts)
            topic = request.fix_topic if kind == "bag" else None
            message = f"no usable fix among {fixes} ({reasons or 'none read'})"
            raise InputError(message, path=request.source, field=topic)
        filtered = 0 if stop.interrupted else _write_filtered(request, navsat, writer)
    if on_progress is not None:
        on_progress(total, total)
    if request.tum_path is not None and published:
        traj = _trajectory(published, "gnss_odometry", config.world_frame)
        write_tum(traj, request.tum_path, replace=request.overwrite)
    rejected = Counter({k: n for k, n in navsat.counts.items() if k != "used"})
    return GnssOutcome(
        kind=kind,
        fixes=fixes,
        published=len(published),
        qualities=dict(sorted(navsat.qualities.items())),
        rejected=dict(sorted(rejected.items())),
        distance_m=_horizontal_length(published),
        datum=navsat.datum,
        datum_source=datum_source,
        warnings=list(navsat.warnings),
        log_stats=log_stats,
        out_bag=request.out_bag,
        tum_path=request.tum_path if published else None,
        filtered_fixes=filtered,
        interrupted=stop.interrupted,
    )


def _write_filtered(request: GnssRequest, navsat: NavsatTransform, writer: BagWriter | None) -> int:
    """``/gps/filtered``: the filter's poses of ``request.filtered_bag`` as latitude/longitude."""
    if request.filtered_bag is None:
        return 0
    if writer is None:
        raise InputError("--filtered needs --out-bag to write /gps/filtered to",
                         path=request.filtered_bag)  # fmt: skip
    count = 0
    for sample in (m.sample for m in read_samples(request.filtered_bag, [request.filtered_topic])):
        if not isinstance(sample, OdometrySample):
            raise InputError(f"expected nav_msgs/Odometry, got {type(sample).__name__}",
                             path=request.filtered_bag, field=request.filtered_topic)  # fmt: skip
        if sample.frame_id not in (navsat.config.world_frame, ""):
            raise InputError(f"poses are in '{sample.frame_id}', the GNSS world frame is "
                             f"'{navsat.config.world_frame}'", path=request.filtered_bag,
                             field=request.filtered_topic)  # fmt: skip
        writer.write(request.filtered_out_topic, navsat.fix_from_world(sample))
        count += 1
    return count


def _horizontal_length(samples: list[OdometrySample]) -> float:
    """Path length in the horizontal plane of the world frame, m."""
    if len(samples) < 2:
        return 0.0
    xy = np.array([s.position_xyz[:2] for s in samples])
    steps = np.diff(xy, axis=0)
    return float(np.sum(np.hypot(steps[:, 0], steps[:, 1])))
