"""The robot description YAML: which topic carries each sensor role, the mounts, the filters.

Example (``configs/robots/husky_gnss_template.yaml``)::

    name: my_husky
    topics:
      wheel_odom: /husky_velocity_controller/odom   # nav_msgs/Odometry
      imu: /imu/data
      gnss: /navsat/fix
    static_transforms:       # [parent, child, x, y, z, yaw, pitch, roll], m and rad
      - [base_link, imu_link, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0]
      - [base_link, gps_link, -0.2, 0.0, 0.6, 0.0, 0.0, 0.0]   # the antenna lever arm
    identity_frames: [odom]  # frames that are base_link itself

A role left out (or ``null``) is detected from the recording's message types
(:mod:`vinenav.pipeline.recording_plan`). The transforms use the words of ``--static-tf``
(``static_transform_publisher``'s ``x y z yaw pitch roll``, frames first) and override the
recording's ``/tf_static``. Frame ids are normalised: a leading ``/`` (common in ROS 1 bags) is
dropped, as tf2 does. Relative paths are relative to the YAML file; a bare name with no suffix
(``navsat_global``, ``ekf_local``) that is no file there names a shipped configuration
(``configs/NAME.yaml``), so a copy of a shipped description works from any folder. Every file
the description names is checked when it is loaded; unknown keys are errors.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from vinenav.errors import InputError, validated
from vinenav.io.yaml_files import load_yaml
from vinenav.pipeline.static_tf import TransformWords, transform_from_words
from vinenav.recording import FRAMES, normalise_frame
from vinenav.types import StaticTransform

CONFIGS_DIR = Path(str(resources.files("vinenav") / "configs"))
"""The shipped configurations (package data; ``configs/`` in a checkout links here)."""
ROBOTS_DIR = CONFIGS_DIR / "robots"
"""The shipped robot descriptions (package data)."""
ROLES = ("wheel_odom", "joint_states", "imu", "gnss", "rgb", "depth", "camera_info", "scan",
         "ground_truth")  # fmt: skip
"""The sensor roles, in the order a plan lists them."""


class RobotTopics(BaseModel):
    """The topic of each role; ``None`` = detect it from the recording, ``""`` = the robot has
    no such sensor (nothing is detected for it).

    Attributes:
        wheel_odom: ``nav_msgs/Odometry`` of the wheels (a base controller's odometry).
        joint_states: ``sensor_msgs/JointState`` of the wheels (vinenav computes the odometry
            with ``wheel_params``).
        imu: ``sensor_msgs/Imu``.
        gnss: ``sensor_msgs/NavSatFix``.
        rgb, depth, camera_info: the RGB-D camera (``sensor_msgs/Image`` twice, ``CameraInfo``).
        scan: ``sensor_msgs/LaserScan`` (the LiDAR reference).
        ground_truth: ``nav_msgs/Odometry`` of the true pose (a simulator, a motion-capture
            system).
    """

    model_config = ConfigDict(extra="forbid")
    wheel_odom: str | None = None
    joint_states: str | None = None
    imu: str | None = None
    gnss: str | None = None
    rgb: str | None = None
    depth: str | None = None
    camera_info: str | None = None
    scan: str | None = None
    ground_truth: str | None = None

    def given(self) -> dict[str, str]:
        """The roles the description names, ``role -> topic``."""
        return {role: topic for role, topic in self.model_dump().items() if topic}

    def absent(self) -> set[str]:
        """The roles the description says the robot does not have (``""``)."""
        return {role for role, topic in self.model_dump().items() if topic == ""}


class GnssSettings(BaseModel):
    """The GNSS stage: navsat parameters and an optional datum (WGS-84 degrees, metres)."""

    model_config = ConfigDict(extra="forbid")
    params: Path | None = None
    datum: tuple[float, float, float] | None = None


class CameraSettings(BaseModel):
    """The RGB-D camera when the recording has no ``camera_info``: pinhole intrinsics of the
    colour image (pixels) and its distortion (OpenCV order k1 k2 p1 p2 [k3])."""

    model_config = ConfigDict(extra="forbid")
    intrinsics: tuple[float, float, float, float] | None = None
    distortion: list[float] = Field(default_factory=list)


class RobotDescription(BaseModel):
    """A robot: its topics by role, its mounts and the filters to run on it.

    Attributes:
        name: the robot's name (shown in the plan and the report).
        topics: see :class:`RobotTopics`.
        wheel_params: wheel geometry YAML for ``joint_states`` (``vinenav wheel-odom --config``).
        static_transforms: ``[parent, child, x, y, z, yaw, pitch, roll]`` (metres, radians).
        identity_frames: sensor frames that coincide with ``base_frame`` (no transform needed).
        base_frame: the body frame (REP-105 ``base_link``).
        gnss: see :class:`GnssSettings`.
        camera: see :class:`CameraSettings`.
        landmarks: the reflector map CSV of the LiDAR reference (``id,x_m,y_m,radius_m``).
        filters: ``name -> robot_localization YAML``; empty = vinenav's defaults (the dual-EKF
            pattern: ``ekf_local``, ``ekf_global``, with a camera ``ekf_vo`` and ``ekf_fused``).
    """

    model_config = ConfigDict(extra="forbid")
    name: str = "robot"
    topics: RobotTopics = Field(default_factory=RobotTopics)
    wheel_params: Path | None = None
    static_transforms: list[TransformWords] = Field(default_factory=list)
    identity_frames: list[str] = Field(default_factory=list)
    base_frame: str = FRAMES.base_link
    gnss: GnssSettings = Field(default_factory=GnssSettings)
    camera: CameraSettings = Field(default_factory=CameraSettings)
    landmarks: Path | None = None
    filters: dict[str, Path] = Field(default_factory=dict)

    @field_validator("static_transforms")
    @classmethod
    def _finite(cls, value: list[tuple[Any, ...]]) -> list[tuple[Any, ...]]:
        for row in value:
            if not np.all(np.isfinite(row[2:])):
                raise ValueError(f"transform {row[0]} -> {row[1]}: x y z yaw pitch roll must be "
                                 "finite numbers")  # fmt: skip
        return value

    def transforms(self) -> list[StaticTransform]:
        """``T_parent_child`` of every listed transform, plus the identity for each identity
        frame (frames normalised)."""
        out = [transform_from_words(row) for row in self.static_transforms]
        base = normalise_frame(self.base_frame)
        for frame in self.identity_frames:
            out.append(
                StaticTransform(base, normalise_frame(frame), np.zeros(3), np.array([0, 0, 0, 1.0]))
            )
        return out


def shipped_configs() -> list[str]:
    """The names of the shipped configurations a description may name bare (``navsat_global``)."""
    return sorted(p.stem for p in CONFIGS_DIR.glob("*.yaml"))


def _resolve_file(base: Path, path: Path, field: str, source: Path | None) -> Path:
    """``path`` as the description at ``source`` (in folder ``base``) names it: absolute,
    relative to ``base``, or a shipped configuration by its bare name (no folder, no suffix).

    Raises:
        InputError: the file does not exist (the description, the field and the path named).
    """
    resolved = path if path.is_absolute() else (base / path).resolve()
    if resolved.is_file():
        return resolved
    bare = path.parent == Path() and path.suffix == ""
    if bare and (CONFIGS_DIR / f"{path.name}.yaml").is_file():
        return CONFIGS_DIR / f"{path.name}.yaml"
    hint = ""
    if not path.is_absolute():
        hint = (f" ({path} is relative to {base}; a shipped configuration is named bare: "
                f"{', '.join(shipped_configs())})")  # fmt: skip
    raise InputError(f"no such file {resolved}{hint}", path=source, field=field)


def robot_from_dict(data: dict[str, Any], source: Path | None = None) -> RobotDescription:
    """Validate ``data``; relative paths are resolved against ``source``'s folder, bare names
    (no suffix) that are no file there name shipped configurations; every named file must exist.

    Raises:
        InputError: one line naming the first bad field and what was expected (a missing file:
            the description, the field and the path).
    """
    robot = validated(RobotDescription, data, source)
    base = source.parent if source is not None else Path.cwd()

    def resolve(path: Path | None, field: str) -> Path | None:
        return None if path is None else _resolve_file(base, path, field, source)

    return robot.model_copy(
        update={
            "wheel_params": resolve(robot.wheel_params, "wheel_params"),
            "landmarks": resolve(robot.landmarks, "landmarks"),
            "gnss": robot.gnss.model_copy(
                update={"params": resolve(robot.gnss.params, "gnss.params")}
            ),
            "filters": {
                name: _resolve_file(base, path, f"filters.{name}", source)
                for name, path in robot.filters.items()
            },
        }
    )


def is_shipped_name(path: Path) -> bool:
    """Whether ``path`` is a bare word (``jackal_test2``) naming a shipped description rather
    than a file."""
    return path.parent == Path() and path.suffix == "" and not path.exists()


def load_robot(path: Path) -> RobotDescription:
    """Read a robot description YAML, or a shipped one by name (``husky_sim``, ``jackal_test2``).

    Raises:
        InputError: no such file or shipped robot, or an invalid description.
    """
    if is_shipped_name(path) and (ROBOTS_DIR / f"{path.name}.yaml").is_file():
        path = ROBOTS_DIR / f"{path.name}.yaml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in ROBOTS_DIR.glob("*.yaml")))
        raise InputError(f"no such robot description (shipped: {known})", path=path)
    data = load_yaml(path, "robot description")
    if not isinstance(data, dict):
        raise InputError("expected a mapping of robot settings", path=path)
    return robot_from_dict(data, path)
