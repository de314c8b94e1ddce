"""Front-end parameters from YAML: wheel odometry (``configs/husky_wheel.yaml``), navsat and the
node's visual odometry (``configs/husky_vo.yaml``).

Both files may be flat mappings or ROS parameter files (``node: {ros__parameters: {...}}`` for
ROS 2, ``node: {...}`` for ROS 1); unknown keys are errors, so a typo never passes silently.
Numbers written without a decimal point in exponent form (``1e-4``, which PyYAML reads as a
string) are accepted. The navsat file takes robot_localization's ``navsat_transform_node`` names
(``magnetic_declination_radians``, ``yaw_offset``, ``zero_altitude``, ``use_local_cartesian``,
``wait_for_datum`` + ``datum: [lat, lon, yaw]``, altitude 0) or vinenav's own
(:class:`~vinenav.odometry.gnss.NavsatConfig` fields, ``datum: [lat, lon, alt]``). Parameters
that only concern a running ROS node (``frequency``, ``delay``, ``broadcast_*``,
``publish_filtered_gps``, ``transform_timeout``) are accepted and ignored; ``use_odometry_yaw:
true`` is refused (offline, the heading at the datum comes from the IMU or the datum).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from vinenav.errors import InputError
from vinenav.io.yaml_files import load_yaml
from vinenav.odometry.gnss import NavsatConfig
from vinenav.odometry.visual.options import FeatureType, LiveVoConfig, VoOptions
from vinenav.odometry.wheel import WheelOdometryConfig

ROS_NODE_ONLY = {"frequency", "delay", "broadcast_utm_transform", "transform_timeout",
                 "broadcast_utm_transform_as_parent_frame", "publish_filtered_gps",
                 "broadcast_cartesian_transform",
                 "broadcast_cartesian_transform_as_parent_frame"}  # fmt: skip


def _load(path: Path, known: set[str]) -> dict[str, Any]:
    data = load_yaml(Path(path), "parameter file")
    if not isinstance(data, dict):
        raise InputError("expected a mapping of parameters", path=path)
    # Unwrap node / ros__parameters levels until the parameters themselves appear.
    while len(data) == 1 and not set(data) & known:
        (inner,) = data.values()
        if not isinstance(inner, dict):
            break
        data = inner.get("ros__parameters", inner)
    return dict(data)


def _number(value: Any, path: Path, name: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(f"expected a number, got {value!r}", path=path, field=name) from None


def read_wheel_config(path: Path) -> WheelOdometryConfig:
    """A :class:`WheelOdometryConfig`; keys are its field names, missing ones keep the defaults.

    Raises:
        InputError: unreadable file, unknown key, wrong type or implausible value.
    """
    fields = {f.name: f for f in dataclasses.fields(WheelOdometryConfig)}
    data = _load(path, set(fields))
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        if name not in fields:
            raise InputError(f"unknown parameter; known: {', '.join(fields)}", path=path,
                             field=name)  # fmt: skip
        if name in ("left_joints", "right_joints"):
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise InputError("expected a list of joint names", path=path, field=name)
            kwargs[name] = tuple(value)
        elif name in ("frame_id", "child_frame_id"):
            kwargs[name] = str(value)
        elif name == "ticks_per_revolution" and value is None:
            kwargs[name] = None
        else:
            kwargs[name] = _number(value, path, name)
    try:
        return WheelOdometryConfig(**kwargs).check()
    except InputError as exc:
        raise InputError(exc.reason, path=path, field=exc.field) from None


def read_navsat_config(path: Path) -> NavsatConfig:
    """A :class:`NavsatConfig` from a navsat_transform (or vinenav) parameter file.

    Raises:
        InputError: unreadable file, unknown key, wrong type or implausible value.
    """
    own = {f.name for f in dataclasses.fields(NavsatConfig)}
    rl = {"use_local_cartesian", "wait_for_datum", "use_odometry_yaw"}
    data = _load(path, own | rl | ROS_NODE_ONLY)
    kwargs: dict[str, Any] = {}
    if data.pop("use_odometry_yaw", False):
        raise InputError("not supported: the heading comes from the IMU or the datum", path=path,
                         field="use_odometry_yaw")  # fmt: skip
    rl_style = "wait_for_datum" in data
    wait_for_datum = bool(data.pop("wait_for_datum", False))
    raw_datum = data.pop("datum", None)
    if "use_local_cartesian" in data:
        kwargs["cartesian"] = "local" if data.pop("use_local_cartesian") else "utm"
    for name, value in data.items():
        if name in ROS_NODE_ONLY:
            continue
        if name not in own:
            raise InputError("unknown parameter", path=path, field=name)
        if name == "zero_altitude":
            kwargs[name] = bool(value)
        elif name == "lever_arm_covariance":
            if not isinstance(value, bool):
                raise InputError("expected true or false", path=path, field=name)
            kwargs[name] = value
        elif name in ("cartesian", "world_frame", "base_link_frame"):
            kwargs[name] = str(value)
        elif name == "rejected_qualities":
            kwargs[name] = tuple(int(_number(v, path, name)) for v in value or [])
        elif name == "quality_scale":
            if not isinstance(value, dict):
                raise InputError("expected a mapping quality -> scale", path=path, field=name)
            kwargs[name] = {int(k): _number(v, path, name) for k, v in value.items()}
        else:
            kwargs[name] = _number(value, path, name)
    if raw_datum is not None and (wait_for_datum or not rl_style):
        if not isinstance(raw_datum, list):
            raise InputError("expected a list", path=path, field="datum")
        values = [_number(v, path, "datum") for v in raw_datum]
        if rl_style and len(values) == 3:  # robot_localization: lat, lon, yaw; altitude 0
            kwargs["datum"], kwargs["datum_yaw_rad"] = (values[0], values[1], 0.0), values[2]
        elif not rl_style and len(values) == 3:
            kwargs["datum"] = tuple(values)
        else:
            expected = "[lat, lon, yaw]" if rl_style else "[lat, lon, alt]"
            raise InputError(f"expected {expected}", path=path, field="datum")
    try:
        return NavsatConfig(**kwargs).check()
    except InputError as exc:
        raise InputError(exc.reason, path=path, field=exc.field) from None


def read_vo_config(path: Path) -> LiveVoConfig:
    """The node's visual odometry (:class:`LiveVoConfig`): its own keys and every
    :class:`VoOptions` field at the top level (``features`` by name: ``gftt-brief``…); missing
    keys keep ``vinenav vo``'s defaults.

    Raises:
        InputError: unreadable file, unknown key, wrong type or implausible value.
    """
    own = {f.name: f for f in dataclasses.fields(LiveVoConfig) if f.name != "options"}
    tracker = {f.name: f for f in dataclasses.fields(VoOptions)}
    data = _load(path, set(own) | set(tracker))
    kwargs: dict[str, Any] = {}
    options: dict[str, Any] = {}
    for name, value in data.items():
        if name in own:
            default = own[name].default
            if isinstance(default, str):
                kwargs[name] = str(value)
            elif isinstance(default, tuple):
                if not isinstance(value, list):
                    raise InputError("expected a list of numbers", path=path, field=name)
                kwargs[name] = tuple(_number(v, path, name) for v in value)
            elif isinstance(default, int):
                kwargs[name] = int(_number(value, path, name))
            else:
                kwargs[name] = _number(value, path, name)
        elif name in tracker:
            default = tracker[name].default
            if name == "features":
                try:
                    options[name] = FeatureType(str(value))
                except ValueError:
                    choices = ", ".join(f.value for f in FeatureType)
                    raise InputError(f"expected one of {choices}", path=path,
                                     field=name) from None  # fmt: skip
            elif isinstance(default, bool):
                if not isinstance(value, bool):
                    raise InputError("expected true or false", path=path, field=name)
                options[name] = value
            elif isinstance(default, int):
                options[name] = int(_number(value, path, name))
            else:
                options[name] = _number(value, path, name)
        else:
            known = ", ".join([*own, *tracker])
            raise InputError(f"unknown parameter; known: {known}", path=path, field=name)
    try:
        return LiveVoConfig(**kwargs, options=VoOptions(**options))
    except InputError as exc:
        raise InputError(exc.reason, path=path, field=exc.field) from None
