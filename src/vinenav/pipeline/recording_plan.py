"""What an experiment will run on a recording: role -> topic -> stages, decided before any work.

Each sensor role (:data:`~vinenav.pipeline.robot_config.ROLES`) takes the topic given with
``--set topics.ROLE=`` (it must be in the recording), else the one the robot description names
(absent from the recording: the role is absent and its stages say so); a role neither names is
detected by message type when exactly one topic fits (several: the run stops and names them;
none: the role is absent and its stages are skipped with the reason). A wheel odometry candidate
whose name says it is something else (a filter's output such as ``/odometry/filtered``, GNSS or
visual odometry) is set aside, and the plan says so. The plan is printed before the run and
saved in ``summary.json``.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vinenav.errors import InputError
from vinenav.fusion.frames import TransformTree
from vinenav.pipeline.robot_config import ROLES, RobotDescription
from vinenav.recording import (
    GNSS_ODOM_TOPIC,
    ROLE_TYPES,
    SIM_TOPICS,
    VO_ODOM_TOPIC,
    WHEEL_ODOM_TOPIC,
    normalise_frame,
)
from vinenav.types import StaticTransform

DRIVING_ROLES = ("wheel_odom", "joint_states", "imu", "gnss", "rgb", "scan")
"""Roles that feed a stage; a recording with none of them has nothing to run on."""
_NOT_WHEELS = {"filtered": "a filter's output", "gps": "GNSS odometry", "gnss": "GNSS odometry",
               "vo": "visual odometry", "visual_odometry": "visual odometry",
               "odometry_vo": "visual odometry"}  # fmt: skip
"""Topic name segments that make a ``nav_msgs/Odometry`` no wheel odometry, and what it is."""
SET_SOURCE = "--set"
"""The source of a role's topic given with ``--set topics.ROLE=TOPIC`` (or an experiment's
``topics``)."""


@dataclass(frozen=True)
class RoleChoice:
    """The topic of one role and how it was chosen.

    Attributes:
        role: the role name.
        topic: the topic, or ``None`` when the recording has none for it.
        source: ``--set``, ``robot description``, ``detected`` or ``absent``.
        note: why a described topic is unused, or what was set aside among the candidates.
    """

    role: str
    topic: str | None
    source: str
    note: str = ""


@dataclass(frozen=True)
class PlannedStage:
    """One stage: its input topics, whether it runs, and why not.

    Attributes:
        name: the stage (``wheel``, ``gnss``, ``vo``, a filter, ``lidar_<method>``).
        inputs: the topics it reads.
        runs: False when it is skipped.
        reason: why it is skipped.
        note: what it does instead of computing (the recorded wheel odometry used as is).
    """

    name: str
    inputs: tuple[str, ...]
    runs: bool
    reason: str = ""
    note: str = ""


@dataclass
class RecordingPlan:
    """Roles, sensor frames and stages of one run.

    Attributes:
        robot: the robot description's name.
        recording: the bag.
        roles: per role, the choice.
        frames: per role with a topic, ``frame -> how it reaches base_link``.
        stages: in run order.
        transforms: every transform known, with where it came from (``/tf_static``, constant
            on ``/tf``, the robot description; later ones win).
        reference: what estimates are scored against (``truth``, ``file``, ``rtk_gnss``,
            ``gnss``, ``none``); set once the GNSS stage has run.
        reference_name: the reference trajectory's name in the scores (a reference file's
            stem, made distinct from the estimates' names); empty for the other kinds.
        notes: settings that do not apply to this run, and other remarks, printed with it.
    """

    robot: str
    recording: Path
    roles: dict[str, RoleChoice]
    frames: dict[str, str] = field(default_factory=dict)
    stages: list[PlannedStage] = field(default_factory=list)
    transforms: list[str] = field(default_factory=list)
    reference: str = "none"
    reference_name: str = ""
    notes: list[str] = field(default_factory=list)

    def topic(self, role: str) -> str | None:
        """The topic of ``role``, ``None`` when absent."""
        choice = self.roles.get(role)
        return None if choice is None else choice.topic

    def why_absent(self, roles: tuple[str, ...], default: str) -> str:
        """Why none of ``roles`` has a topic: what was named and is not in the recording (or
        that the robot has none), else ``default`` (nothing of their type was found)."""
        choices = [c for role in roles if (c := self.roles.get(role)) is not None]
        reasons = [f"{c.role}: {c.note}" for c in choices if c.topic is None and c.note]
        return "; ".join(reasons) or default

    def planned(self, name: str) -> PlannedStage | None:
        """The stage called ``name``, if planned."""
        return next((s for s in self.stages if s.name == name), None)

    def remap(self) -> tuple[tuple[str, str], ...]:
        """Topic remapping for filter parameter files written for the simulator's names: its
        IMU topic -> this robot's, and ``/odometry/wheel`` -> the robot's own wheel odometry when
        it records one (instead of joint states)."""
        pairs: list[tuple[str, str]] = []
        imu = self.topic("imu")
        if imu is not None and imu != SIM_TOPICS.imu:
            pairs.append((SIM_TOPICS.imu, imu))
        wheel = self.topic("wheel_odom")
        if wheel is not None and self.topic("joint_states") is None:
            pairs.append((WHEEL_ODOM_TOPIC, wheel))
        return tuple(pairs)

    def add(
        self, name: str, inputs: tuple[str, ...], reason: str = "", note: str = ""
    ) -> PlannedStage:
        """Record a stage; it runs when ``reason`` is empty."""
        stage = PlannedStage(name, inputs, not reason, reason, note)
        self.stages.append(stage)
        return stage

    def lines(self) -> list[str]:
        """The plan as text: roles, then stages (skipped ones with their reason)."""
        out = [f"robot: {self.robot}    recording: {self.recording}"]
        for role in ROLES:
            choice = self.roles[role]
            if choice.topic is None and not choice.note:
                continue
            where = f" ({choice.note})" if choice.note else ""
            frame = self.frames.get(role)
            frame_text = f"  frame {frame}" if frame else ""
            out.append(f"  {role:<13} {choice.topic or '-':<42} {choice.source}{where}{frame_text}")
        if self.transforms:
            out.append("transforms:")
            out.extend(f"  {line}" for line in self.transforms)
        out.append("stages:")
        for stage in self.stages:
            if stage.runs:
                note = f"  ({stage.note})" if stage.note else ""
                out.append(f"  {stage.name:<13} <- {', '.join(stage.inputs) or '-'}{note}")
            else:
                out.append(f"  {stage.name:<13} skipped: {stage.reason}")
        named = f" ({self.reference_name})" if self.reference_name else ""
        out.append(f"reference: {self.reference}{named}")
        out.extend(f"note: {note}" for note in self.notes)
        return out

    def to_json(self) -> dict[str, Any]:
        """The plan for ``summary.json``."""
        return {
            "robot": self.robot,
            "recording": str(self.recording),
            "roles": {
                role: {"topic": c.topic, "source": c.source, "note": c.note}
                for role, c in self.roles.items()
                if c.topic is not None or c.note
            },
            "frames": dict(self.frames),
            "transforms": list(self.transforms),
            "stages": [
                {
                    "name": s.name,
                    "inputs": list(s.inputs),
                    "runs": s.runs,
                    "reason": s.reason,
                    "note": s.note,
                }
                for s in self.stages
            ],
            "reference": self.reference,
            "reference_name": self.reference_name,
            "notes": list(self.notes),
        }


def _fits(role: str, topic: str) -> bool:
    """Whether a topic of the role's message type can be that role (by its name)."""
    name = topic.lower()
    segments = set(name.strip("/").split("/"))
    if role == "ground_truth":
        return "truth" in name
    if role == "wheel_odom":
        return "truth" not in name and not segments & set(_NOT_WHEELS)
    if role == "depth":
        return "depth" in name
    if role in ("rgb", "camera_info"):
        return "depth" not in name
    return True


def _of_type(types: dict[str, str], expected: str) -> str:
    """The recording's topics of type ``expected``, for messages (``none``)."""
    return ", ".join(sorted(t for t, ty in types.items() if ty == expected)) or "none"


def _set_aside(role: str, types: dict[str, str]) -> str:
    """The note on wheel odometry candidates set aside by their names (empty for other
    roles): which, what they are, and how to take one anyway."""
    if role != "wheel_odom":
        return ""
    expected = ROLE_TYPES[role]
    notes = []
    for topic in sorted(t for t, ty in types.items() if ty == expected):
        what = [w for seg, w in _NOT_WHEELS.items() if seg in topic.lower().strip("/").split("/")]
        if what and "truth" not in topic.lower():
            notes.append(f"{topic} set aside: {what[0]}, not wheel odometry (--set "
                         f"topics.{role}={topic} to use it)")  # fmt: skip
    return "; ".join(notes)


def choose_roles(
    types: dict[str, str],
    robot: RobotDescription,
    recording: Path,
    set_roles: Collection[str] = (),
) -> dict[str, RoleChoice]:
    """Each role's topic: the description's, else the only topic of its type that fits.

    ``set_roles`` are the roles whose topic in ``robot.topics`` was given with ``--set`` (the
    user named it for this recording: it must be there).

    Raises:
        InputError: a topic given with ``--set`` that the recording lacks; a named topic of the
            wrong type; several candidates for a role (named, with how to choose); no topic for
            any role that feeds a stage (the recording's topics are named).
    """
    given = robot.topics.given()
    roles: dict[str, RoleChoice] = {}
    for role in ROLES:
        expected = ROLE_TYPES[role]
        source = SET_SOURCE if role in set_roles else "robot description"
        if role in robot.topics.absent():
            roles[role] = RoleChoice(role, None, source, "none on this robot")
            continue
        topic = given.get(role)
        if topic is not None:
            if topic not in types and source == SET_SOURCE:
                raise InputError(
                    f"{topic} (given with --set) is not in the recording; its {expected} "
                    f"topics: {_of_type(types, expected)}",
                    path=recording,
                    field=f"topics.{role}",
                )
            if topic not in types:
                note = (f"{topic}, named by the robot description, is not in the recording; "
                        f"its {expected} topics: {_of_type(types, expected)}")  # fmt: skip
                roles[role] = RoleChoice(role, None, source, note)
                continue
            if types[topic] != expected:
                raise InputError(
                    f"{topic} is {types[topic]}, the {role} role needs {expected}",
                    path=recording,
                    field=f"topics.{role}",
                )
            roles[role] = RoleChoice(role, topic, source)
            continue
        candidates = sorted(t for t, ty in types.items() if ty == expected and _fits(role, t))
        if role == "camera_info" and len(candidates) > 1 and "rgb" in roles:
            rgb = roles["rgb"].topic
            near = [c for c in candidates if rgb and c.rsplit("/", 1)[0] == rgb.rsplit("/", 1)[0]]
            candidates = near or candidates
        if len(candidates) > 1:
            raise InputError(
                f"several {expected} topics could be the {role} role: {', '.join(candidates)}; "
                f"name one with --set topics.{role}=TOPIC or in the robot description",
                path=recording,
                field=f"topics.{role}",
            )
        aside = _set_aside(role, types)
        if candidates:
            roles[role] = RoleChoice(role, candidates[0], "detected", aside)
        else:
            roles[role] = RoleChoice(role, None, "absent", aside)
    if not any(roles[r].topic for r in DRIVING_ROLES):
        listing = ", ".join(f"{t} ({ty})" for t, ty in sorted(types.items())) or "none"
        wanted = sorted({ROLE_TYPES[r] for r in DRIVING_ROLES})
        raise InputError(
            f"no usable topic (expected one of {', '.join(wanted)}); it has: {listing}",
            path=recording,
        )
    return roles


def check_frames(
    plan: RecordingPlan,
    sensor_frames: dict[str, str],
    transforms: list[StaticTransform],
    base_frame: str,
) -> None:
    """Record how each sensor frame reaches ``base_frame`` (``plan.frames``).

    Raises:
        InputError: a sensor frame with no transform chain to the base frame (what to do is
            said: describe it, give it with ``--static-tf``, or declare it identity).
    """
    tree = TransformTree(transforms)
    base = normalise_frame(base_frame)
    for role, frame in sensor_frames.items():
        frame = normalise_frame(frame)
        if not frame or frame == base:
            plan.frames[role] = f"{frame or base} (the base frame)"
            continue
        if tree.lookup(base, frame) is None:
            raise InputError(
                f"the {role} frame '{frame}' (of {plan.topic(role)}) has no transform to "
                f"'{base}': give it with --static-tf {base} {frame} X Y Z YAW PITCH ROLL "
                "(metres, radians) or in the robot description's static_transforms, or list it "
                "in the description's identity_frames if it is the base frame",
                path=plan.recording,
                field="static_transforms",
            )
        plan.frames[role] = frame


def produced_topics(plan: RecordingPlan, front_ends: list[str]) -> set[str]:
    """Topics available to the filters: the recording's role topics, and the odometry of the
    front-end stages that run (``wheel``, ``gnss``, ``vo``)."""
    topics = {c.topic for c in plan.roles.values() if c.topic is not None}
    outputs = {"wheel": WHEEL_ODOM_TOPIC, "gnss": GNSS_ODOM_TOPIC, "vo": VO_ODOM_TOPIC}
    return topics | {outputs[name] for name in front_ends if name in outputs}
