"""An experiment's setup: the robot, its filters and GNSS parameters, and the plan of stages.

The robot is the experiment's ``robot`` description, else the simulator's Husky for a simulated
run, else one whose every role is detected from the recording. Filters are the experiment's,
else the description's, else vinenav's defaults: the dual-EKF pattern (``ekf_local`` in
``odom``, ``ekf_global`` in ``map`` with GNSS), plus ``ekf_vo`` and ``ekf_fused`` when there is
a camera. The plan (:class:`~vinenav.pipeline.recording_plan.RecordingPlan`) says which stage
runs on which topics, and why the others do not, before anything runs.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vinenav.errors import InputError
from vinenav.io.rl_params import read_rl_params
from vinenav.io.rosbag.poses import POSE_MSGTYPES, read_pose_topic
from vinenav.io.rosbag.read import bag_time_range, read_samples, read_static_transforms
from vinenav.names import unique_names
from vinenav.odometry.gnss import FixQuality, fix_quality_of
from vinenav.pipeline.experiment_config import ExperimentConfig, simulation_only_settings
from vinenav.pipeline.fuse import remapped
from vinenav.pipeline.recording_plan import (
    RecordingPlan,
    check_frames,
    choose_roles,
    produced_topics,
)
from vinenav.pipeline.robot_config import (
    CONFIGS_DIR,
    ROBOTS_DIR,
    RobotDescription,
    RobotTopics,
    load_robot,
)
from vinenav.recording import (
    GNSS_ODOM_TOPIC,
    LANDMARKS_FILE,
    ROLE_TYPES,
    SIM_TOPICS,
    STAGES,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    VO_ODOM_TOPIC,
    WHEEL_ODOM_TOPIC,
)
from vinenav.types import NavSatFixSample, StaticTransform, Trajectory

SIM_ROBOT = ROBOTS_DIR / "husky_sim.yaml"
NAVSAT_GLOBAL = CONFIGS_DIR / "navsat_global.yaml"
FRAME_ROLES = {"imu": "frame_id", "gnss": "frame_id", "wheel_odom": "child_frame_id",
               "rgb": "frame_id", "scan": "frame_id"}  # fmt: skip
"""Roles whose messages must be placed on ``base_link``, and the field naming their frame."""


def default_filters(camera: bool) -> dict[str, Path]:
    """vinenav's filters for a robot that names none (the dual-EKF pattern, and VO with a
    camera)."""
    filters = {"ekf_local": CONFIGS_DIR / "ekf_local.yaml",
               "ekf_global": CONFIGS_DIR / "ekf_global.yaml"}  # fmt: skip
    if camera:
        filters |= {"ekf_vo": CONFIGS_DIR / "thesis_ekf_vo.yaml",
                    "ekf_fused": CONFIGS_DIR / "fused.yaml"}  # fmt: skip
    return filters


@dataclass(frozen=True)
class Setup:
    """The robot and the parameter files of one experiment.

    Attributes:
        robot: the description (its ``topics`` with the experiment's overrides).
        filters: ``name -> robot_localization YAML``; ``None`` until the plan chose defaults.
        gnss_params: navsat parameters of the GNSS stage (``None``: navsat defaults).
        set_roles: the roles whose topic the experiment gives (``--set topics.ROLE=``).
        set_transforms: how many of ``robot.static_transforms`` (the last ones) the experiment
            gives (``--static-tf``).
    """

    robot: RobotDescription
    filters: dict[str, Path] | None
    gnss_params: Path | None
    set_roles: frozenset[str] = frozenset()
    set_transforms: int = 0

    def inputs(self) -> list[Path | None]:
        """Files the run reads besides the recording."""
        robot = self.robot
        return [*(self.filters or {}).values(), self.gnss_params, robot.wheel_params,
                robot.landmarks]  # fmt: skip


def resolve_setup(config: ExperimentConfig) -> Setup:
    """The robot, filters and GNSS parameters of ``config`` (see the module's docstring).

    Raises:
        InputError: a missing or invalid robot description, an unknown role in ``topics``.
    """
    if config.robot is not None:
        robot = load_robot(config.robot)
    elif config.scenario is not None:
        robot = load_robot(SIM_ROBOT)
    else:
        robot = RobotDescription(name="detected from the recording")
    if config.topics:
        data = {**robot.topics.model_dump(), **config.topics}
        unknown = sorted(set(config.topics) - set(RobotTopics.model_fields))
        if unknown:
            known = ", ".join(RobotTopics.model_fields)
            raise InputError(f"unknown role(s) {unknown}; roles are {known}", field="topics")
        robot = robot.model_copy(update={"topics": RobotTopics.model_validate(data)})
    if config.static_transforms:
        rows = [*robot.static_transforms, *config.static_transforms]
        robot = robot.model_copy(update={"static_transforms": rows})
    filters = dict(config.filters) or dict(robot.filters) or None
    gnss_params = config.gnss_params or robot.gnss.params
    if gnss_params is None and filters is None:
        gnss_params = NAVSAT_GLOBAL
    set_roles = frozenset(role for role, topic in config.topics.items() if topic is not None)
    return Setup(robot, filters, gnss_params, set_roles, len(config.static_transforms))


def _sensor_frames(bag: Path, plan: RecordingPlan) -> dict[str, str]:
    """The frame of each placed role's first message."""
    topics = {t: role for role in FRAME_ROLES if (t := plan.topic(role)) is not None}
    frames: dict[str, str] = {}
    for message in read_samples(bag, list(topics)):
        role, sample = topics[message.topic], message.sample
        if role not in frames:
            frames[role] = str(getattr(sample, FRAME_ROLES[role]))
        if len(frames) == len(topics):
            break
    return frames


def plan_recording(
    config: ExperimentConfig, setup: Setup, bag: Path, types: dict[str, str]
) -> tuple[RecordingPlan, Setup, list[StaticTransform]]:
    """The plan of a run on ``bag``, the setup with its filters chosen, and the transforms
    the description adds to the recording's.

    Raises:
        InputError: ambiguous or unusable roles, a sensor frame with no transform to the base.
    """
    robot = setup.robot
    plan = RecordingPlan(robot.name, bag, choose_roles(types, robot, bag, setup.set_roles))
    ignored = simulation_only_settings(config) if config.bag is not None else []
    if ignored:
        plan.notes.append(f"{', '.join(ignored)}: simulation settings, not used on a recording "
                          "(the whole recording is used as it was recorded)")  # fmt: skip
    recorded = read_static_transforms(bag)
    moving = read_static_transforms(bag, TF_TOPIC) if TF_TOPIC in types else []
    constant = constant_transforms(moving)
    described = robot.transforms()
    given = [*constant, *described]
    plan.transforms = transform_lines(
        [(t, TF_STATIC_TOPIC) for t in recorded]
        + [(t, f"constant on {TF_TOPIC}") for t in constant]
        + list(zip(described, _described_sources(robot, setup.set_transforms), strict=True))
    )
    check_frames(plan, _sensor_frames(bag, plan), [*recorded, *given], robot.base_frame)
    if setup.filters is None:
        filters = default_filters(plan.topic("rgb") is not None)
        setup = dataclasses.replace(setup, filters=filters)
    _plan_front_ends(plan, robot.camera.intrinsics)
    _plan_filters(plan, setup, types)
    _plan_lidar(plan, config)
    _plan_recorded(plan, config, types)
    _plan_reference(plan, config, bag)
    return plan, setup, given


def constant_transforms(
    transforms: list[StaticTransform], tolerance: float = 1e-6
) -> list[StaticTransform]:
    """The transforms of ``transforms`` (``/tf``, in record order) that never change: every
    translation within ``tolerance`` metres and every quaternion within ``tolerance`` (up to
    sign) of the first of its ``parent -> child`` pair."""
    first: dict[tuple[str, str], StaticTransform] = {}
    moving: set[tuple[str, str]] = set()
    for tf in transforms:
        key = (tf.parent_frame, tf.child_frame)
        ref = first.setdefault(key, tf)
        dq = min(np.abs(tf.quat_xyzw - ref.quat_xyzw).max(),
                 np.abs(tf.quat_xyzw + ref.quat_xyzw).max())  # fmt: skip
        if np.abs(tf.translation_xyz - ref.translation_xyz).max() > tolerance or dq > tolerance:
            moving.add(key)
    return [tf for key, tf in first.items() if key not in moving]


def _described_sources(robot: RobotDescription, set_transforms: int) -> list[str]:
    """The source of each of ``robot.transforms()``: the description's rows, the experiment's
    (``--static-tf``, the last ``set_transforms`` rows), then the identity frames."""
    rows = len(robot.static_transforms)
    return (["robot description"] * (rows - set_transforms) + ["--static-tf"] * set_transforms
            + ["robot description (identity_frames)"] * len(robot.identity_frames))  # fmt: skip


def _xyz(tf: StaticTransform) -> str:
    x, y, z = tf.translation_xyz.tolist()
    return f"({x:.3f}, {y:.3f}, {z:.3f}) m"


def transform_lines(transforms: list[tuple[StaticTransform, str]]) -> list[str]:
    """The plan's transform lines from ``(transform, source)`` in order of precedence (later
    ones win, as in the transform tree): one line per frame pair, the one used, with its
    source and what it overrode."""
    used: dict[frozenset[str], tuple[StaticTransform, str, list[str]]] = {}
    for tf, source in transforms:
        key = frozenset((tf.parent_frame, tf.child_frame))
        previous = used.get(key)
        overridden = []
        if previous is not None:
            overridden = [*previous[2], f"{previous[1]}'s {_xyz(previous[0])}"]
        used[key] = (tf, source, overridden)
    lines = []
    for tf, source, overridden in used.values():
        over = f" (overrides {'; '.join(overridden)})" if overridden else ""
        lines.append(f"{tf.parent_frame} -> {tf.child_frame} {_xyz(tf)}, {source}{over}")
    return lines


def _plan_front_ends(
    plan: RecordingPlan, intrinsics: tuple[float, float, float, float] | None
) -> None:
    joints, wheel_odom = plan.topic("joint_states"), plan.topic("wheel_odom")
    if joints is not None:
        plan.add(STAGES.wheel, (joints,))
    elif wheel_odom is not None:
        plan.add(STAGES.wheel, (wheel_odom,), note="the recorded wheel odometry, as it is")
    else:
        why = plan.why_absent(("wheel_odom", "joint_states"),
                              "no joint states or wheel odometry in the recording")  # fmt: skip
        plan.add(STAGES.wheel, (), why)
    gnss, imu = plan.topic("gnss"), plan.topic("imu")
    if gnss is None:
        plan.add(STAGES.gnss, (), plan.why_absent(("gnss",), "no sensor_msgs/NavSatFix in the "
                                                  "recording"))  # fmt: skip
    else:
        plan.add(STAGES.gnss, (gnss,) + ((imu,) if imu else ()))
    rgb, depth, info = (plan.topic(r) for r in ("rgb", "depth", "camera_info"))
    if rgb and depth and (info or intrinsics):
        plan.add(STAGES.vo, (rgb, depth, info or ""))
    else:
        plan.add(STAGES.vo, (), "no RGB-D camera (colour and depth topics, and camera_info or "
                 "the description's camera intrinsics)")  # fmt: skip


SIM_ROLE_TOPICS = {"imu": SIM_TOPICS.imu, "gnss": SIM_TOPICS.gnss, "joint_states":
                   SIM_TOPICS.joint_states, "ground_truth": SIM_TOPICS.ground_truth}  # fmt: skip
"""Roles whose simulator topic a shipped filter may read (remapped to the robot's)."""
STAGE_OUTPUTS = {WHEEL_ODOM_TOPIC: STAGES.wheel, GNSS_ODOM_TOPIC: STAGES.gnss,
                 VO_ODOM_TOPIC: STAGES.vo}  # fmt: skip
"""The odometry topic each front-end stage makes, and the stage."""


def _why_missing(plan: RecordingPlan, topic: str, types: dict[str, str]) -> str:
    """Why a filter's input ``topic`` is in no input: the stage that makes it is skipped, or
    the role it stands for has no topic, or the recording has it under no role."""
    stage = plan.planned(STAGE_OUTPUTS.get(topic, ""))
    if stage is not None and not stage.runs:
        return f"{topic}, the output of the {stage.name} stage, which is skipped"
    for role, sim_topic in SIM_ROLE_TOPICS.items():
        if plan.topic(role) is None and topic == sim_topic:
            why = plan.why_absent((role,), f"no {ROLE_TYPES[role]} in the recording")
            return f"{topic}, the {role} role, which has no topic ({why})"
    if topic in types:
        return (f"{topic}, which is in the recording but no role's topic (name it with --set "
                "topics.ROLE=TOPIC)")  # fmt: skip
    return f"{topic}, which is neither in the recording nor made by a stage"


def _plan_filters(plan: RecordingPlan, setup: Setup, types: dict[str, str]) -> None:
    running = [s.name for s in plan.stages if s.runs and not s.note]
    available = produced_topics(plan, running)
    for name, path in (setup.filters or {}).items():
        params = remapped(read_rl_params(path), dict(plan.remap()))
        topics = tuple(s.topic for s in params.sensors)
        missing = sorted(t for t in topics if t not in available)
        reason = "; ".join(_why_missing(plan, t, types) for t in missing)
        plan.add(name, topics, f"missing input {reason}" if missing else "")


def _plan_lidar(plan: RecordingPlan, config: ExperimentConfig) -> None:
    scan = plan.topic("scan")
    for method in config.groundtruth_methods:
        name = STAGES.lidar(method)
        if scan is None:
            plan.add(name, (), "no sensor_msgs/LaserScan in the recording")
            continue
        plan.add(name, (scan,))


RECORDED_NOTE = "recorded, scored as it is"
"""The plan note of an estimate the experiment reads instead of computing."""


def _plan_recorded(plan: RecordingPlan, config: ExperimentConfig, types: dict[str, str]) -> None:
    """The ``estimates`` of the experiment: names free, topics of the recording that hold poses,
    files that exist (their content is checked when read)."""
    taken = {stage.name for stage in plan.stages} | {STAGES.truth, "rtk_gnss"}
    for name, source in config.estimates.items():
        where = f"estimates.{name}"
        if name in taken:
            raise InputError(f"the name {name!r} is a stage or reference of this experiment; "
                             "choose another", field=where)  # fmt: skip
        if source.file is not None and not source.file.exists():
            raise InputError("no such trajectory file or bag", path=source.file, field=where)
        if source.file is None and source.topic is not None:
            kind = types.get(source.topic)
            poses = sorted(t for t, k in types.items() if k in POSE_MSGTYPES)
            if kind not in POSE_MSGTYPES:
                found = f"it is {kind}" if kind else "the recording has no such topic"
                raise InputError(f"{source.topic}: expected a pose topic ({found}; pose topics "
                                 f"there: {', '.join(poses) or 'none'})", field=where)  # fmt: skip
        plan.add(name, (source.describe(),), note=RECORDED_NOTE)


def _plan_reference(plan: RecordingPlan, config: ExperimentConfig, bag: Path) -> None:
    """The plan's reference; a ``--reference`` file is read and must overlap the recording in
    time, and is named after its stem (distinct from the estimates).

    Raises:
        InputError: an unreadable reference file, or one whose stamps do not overlap the
            recording's (the file and both time ranges named).
    """
    plan.reference = _reference_kind(config, plan, bag)
    path = config.reference
    if path is None:
        return
    from vinenav.io.trajectories import read_tum

    stamps = read_tum(path).stamps_s
    if stamps is None or stamps.size == 0:
        raise InputError("no poses to score against", path=path, field="reference")
    first, last = bag_time_range(bag)
    tol = config.t_max_diff_s
    if stamps[0] > last + tol or stamps[-1] < first - tol:
        raise InputError(f"its stamps {stamps[0]:.3f}–{stamps[-1]:.3f} s do not overlap the "
                         f"recording's {first:.3f}–{last:.3f} s ({bag}): a reference must "
                         "share the recording's clock", path=path, field="reference")  # fmt: skip
    if plan.reference == STAGES.truth:
        plan.notes.append(f"the reference file {path} is not used: the recording has its ground "
                          f"truth {plan.topic('ground_truth')} (--set topics.ground_truth= to "
                          "score against the file)")  # fmt: skip
    elif plan.reference == "file":
        taken = [s.name for s in plan.stages] + [STAGES.truth, "rtk_gnss"]
        plan.reference_name = unique_names([*taken, path.stem])[-1]


def _reference_kind(config: ExperimentConfig, plan: RecordingPlan, bag: Path) -> str:
    if plan.topic("ground_truth") is not None:
        return STAGES.truth
    if config.reference is not None:
        return "file"
    gnss = plan.topic("gnss")
    if gnss is None:
        return "none"
    qualities = fix_qualities(bag, gnss)[1]
    return "rtk_gnss" if np.any(qualities == FixQuality.RTK_FIXED) else "gnss"


def fix_qualities(bag: Path, topic: str) -> tuple[np.ndarray, np.ndarray]:
    """Stamps (s) and NMEA GGA qualities of the fixes on ``topic``."""
    stamps, quality = [], []
    for message in read_samples(bag, [topic]):
        sample = message.sample
        if isinstance(sample, NavSatFixSample):
            stamps.append(sample.stamp_s)
            quality.append(int(fix_quality_of(sample)))
    return np.asarray(stamps, dtype=np.float64), np.asarray(quality, dtype=np.int64)


def reference_trajectory(
    plan: RecordingPlan, config: ExperimentConfig, bag: Path, gnss: Trajectory | None
) -> Trajectory | None:
    """The trajectory of ``plan.reference``: the true pose, the given TUM file, the GNSS
    odometry at its RTK-fixed fixes or at all of them; ``None`` for ``none``."""
    from vinenav.io.trajectories import read_tum

    kind = plan.reference
    if kind == STAGES.truth:
        topic = plan.topic("ground_truth")
        return None if topic is None else read_pose_topic(bag, topic, name=STAGES.truth)
    if kind == "file" and config.reference is not None:
        return read_tum(config.reference, name=plan.reference_name or config.reference.stem)
    if kind in ("rtk_gnss", "gnss") and gnss is not None and gnss.stamps_s is not None:
        topic = plan.topic("gnss")
        if kind == "rtk_gnss" and topic is not None:
            stamps, quality = fix_qualities(bag, topic)
            fixed = stamps[quality == FixQuality.RTK_FIXED]
            keep = np.isin(np.round(gnss.stamps_s, 6), np.round(fixed, 6))
            return dataclasses.replace(gnss.select(np.flatnonzero(keep)), name=kind)
        return dataclasses.replace(gnss, name=kind)
    return None


def landmarks_path(robot: RobotDescription, bag: Path) -> Path | None:
    """The reflector map: the description's, else ``BAG/landmarks.csv`` when there is one."""
    if robot.landmarks is not None:
        return robot.landmarks
    beside = bag / LANDMARKS_FILE
    return beside if beside.is_file() else None
