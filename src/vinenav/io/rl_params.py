"""robot_localization filter parameters (``ekf_node`` / ``ukf_node``) from users' YAML files.

Two layouts are read: ROS 2 (``<node_name>: ros__parameters: {...}``, possibly under namespaces;
``node`` picks one when several nodes are present) and ROS 1 (the parameters at the top level, or
under one node-name key). Numbers such as ``1e-9`` that PyYAML (YAML 1.1) reads as strings are
accepted as floats, as ROS's own parser does. Matrices are 225 row-major entries or the 15
diagonal values. The result is the one parameter model,
:class:`~vinenav.filter_params.FilterParams`, which holds robot_localization's defaults (a key
left out takes its default there). Unknown keys end up in its ``warnings`` with the closest known
key ("did you mean two_d_mode?"), or raise with ``strict``; values of the wrong type or size,
values the model refuses, and negative variances on the diagonal of the covariance matrices,
raise :class:`~vinenav.errors.InputError` naming the file and the key.

Two vinenav extensions, which robot_localization itself ignores: ``<sensor>_covariance_scale:
[pose, twist, acceleration]`` multiplies the covariance each message reports for that part (a
differential pose sensor's measurements are twists) before it is fused; ``vinenav tune`` writes
it. Absent, it is ``[1, 1, 1]`` and the filter is robot_localization's (scale the covariance at
its source to carry a tuned value there). ``publish_on_measurement: true`` publishes a state at
each message's arrival instead of at the next cycle (:mod:`vinenav.fusion.localizer`); absent or
false, the cycles are robot_localization's.
"""

from __future__ import annotations

import difflib
import functools
import math
import re
from collections.abc import Callable
from dataclasses import fields
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yaml
from numpy.typing import NDArray

from vinenav.errors import InputError
from vinenav.filter_params import (
    SENSOR_KINDS,
    STATE_NAMES,
    STATE_SIZE,
    FilterParams,
    SensorParams,
)
from vinenav.io.yaml_files import load_yaml
from vinenav.recording import normalise_frame

Array = NDArray[np.float64]
_T = TypeVar("_T")
_SENSOR_KEY = re.compile(r"^(odom|pose|twist|imu)(\d+)(?:_(.+))?$")
# Keys only a filter node has (navsat_transform_node also has ``frequency``).
_FILTER_HINTS = (
    "process_noise_covariance", "initial_estimate_covariance", "odom0", "imu0", "pose0",
    "twist0", "world_frame", "base_link_frame", "two_d_mode", "filter_type",
)  # fmt: skip

# Parameters robot_localization's filter nodes read that change nothing here (ROS plumbing).
_IGNORED = frozenset(
    {
        "use_sim_time", "clear_params", "print_diagnostics", "debug", "debug_out_file",
        "publish_acceleration", "transform_time_offset", "transform_timeout",
        "reset_on_time_jump", "tf_prefix", "stamped_control",
        "diagnostic_updater", "qos_overrides",
    }
)  # fmt: skip
_SENSOR_SUFFIXES = frozenset(
    {
        "config", "differential", "relative", "queue_size", "nodelay", "pose_use_child_frame",
        "rejection_threshold", "pose_rejection_threshold", "twist_rejection_threshold",
        "linear_acceleration_rejection_threshold", "remove_gravitational_acceleration",
        "covariance_scale",
    }
)  # fmt: skip
# The YAML keys of FilterParams by type; their defaults are the model's.
_FLOATS = (
    "frequency", "sensor_timeout", "history_length", "control_timeout",
    "gravitational_acceleration", "alpha", "kappa", "beta",
)  # fmt: skip
_BOOLS = (
    "disabled_at_startup", "two_d_mode", "smooth_lagged_data", "dynamic_process_noise_covariance",
    "use_control",
    "predict_to_current_time", "permit_corrected_publication", "publish_tf",
)  # fmt: skip
_VINENAV_BOOLS = ("publish_on_measurement",)
"""vinenav's own keys (robot_localization ignores them), booleans."""
_STRINGS = ("filter_type", "map_frame", "odom_frame", "base_link_frame", "base_link_frame_output")
_MATRICES = ("process_noise_covariance", "initial_estimate_covariance")
_SIX = ("acceleration_limits", "acceleration_gains", "deceleration_limits", "deceleration_gains")
_DEFAULTS: dict[str, Any] = {f.name: f.default for f in fields(FilterParams)}
_SENSOR_DEFAULTS: dict[str, Any] = {f.name: f.default for f in fields(SensorParams)}


class _Reader:
    """Typed access to one node's parameter mapping, raising errors that name the key."""

    def __init__(self, params: dict[str, Any], path: Path) -> None:
        self.params = params
        self.path = path

    def error(self, key: str, message: str) -> InputError:
        return InputError(message, path=self.path, field=key)

    def build(self, make: Callable[[], _T]) -> _T:
        """``make()``, its :class:`InputError` (naming the key) given this file's path."""
        try:
            return make()
        except InputError as exc:
            raise InputError(exc.reason, path=self.path, field=exc.field) from None

    def number(self, key: str, value: Any) -> float:
        if isinstance(value, bool):
            raise self.error(key, f"expected a number, got {value!r}")
        if isinstance(value, int | float):
            return float(value)
        if isinstance(value, str):
            try:
                return float(value.strip())
            except ValueError:
                pass
        raise self.error(key, f"expected a number, got {value!r}")

    def floating(self, key: str, default: float | None) -> float | None:
        if key not in self.params:
            return default
        value = self.number(key, self.params[key])
        if math.isnan(value):
            raise self.error(key, "is NaN")
        return value

    def boolean(self, key: str, default: bool) -> bool:
        value = self.params.get(key, default)
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.strip().lower() in ("true", "false"):
            return value.strip().lower() == "true"
        raise self.error(key, f"expected true or false, got {value!r}")

    def string(self, key: str, default: str) -> str:
        value = self.params.get(key, default)
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {value!r}")
        return value.strip()

    def bools(self, key: str, size: int) -> tuple[bool, ...] | None:
        if key not in self.params:
            return None
        value = self.params[key]
        if not isinstance(value, list) or len(value) != size:
            got = f"{len(value)} values" if isinstance(value, list) else repr(value)
            raise self.error(key, f"expected a list of {size} booleans, got {got}")
        out = []
        for item in value:
            if isinstance(item, bool):
                out.append(item)
            elif isinstance(item, int) and item in (0, 1):
                out.append(bool(item))
            else:
                raise self.error(key, f"expected booleans, got {item!r}")
        return tuple(out)

    def numbers(self, key: str, sizes: tuple[int, ...]) -> Array | None:
        if key not in self.params:
            return None
        value = self.params[key]
        if not isinstance(value, list) or len(value) not in sizes:
            got = f"{len(value)} values" if isinstance(value, list) else repr(value)
            want = " or ".join(str(s) for s in sizes)
            raise self.error(key, f"expected a list of {want} numbers, got {got}")
        arr = np.array([self.number(key, v) for v in value], dtype=np.float64)
        if not np.all(np.isfinite(arr)):
            raise self.error(key, "holds NaN or inf")
        return arr

    def matrix(self, key: str) -> Array | None:
        flat = self.numbers(key, (STATE_SIZE, STATE_SIZE * STATE_SIZE))
        if flat is None:
            return None
        mat = np.diag(flat) if flat.size == STATE_SIZE else flat.reshape(STATE_SIZE, STATE_SIZE)
        if not np.allclose(mat, mat.T, rtol=1e-9, atol=1e-12):
            raise self.error(key, "matrix is not symmetric")
        negative = np.flatnonzero(np.diag(mat) < 0.0)
        if negative.size:
            i = int(negative[0])
            where = f"value {i}" if flat.size == STATE_SIZE else f"entry [{i}][{i}]"
            raise self.error(
                key,
                f"{where} (variance of {STATE_NAMES[i]}) is negative ({float(mat[i, i])!r}); "
                "variances must be >= 0",
            )
        return mat


def _find_nodes(doc: Any, prefix: str = "") -> dict[str, dict[str, Any]]:
    """Every ``<name>: {ros__parameters: {...}}`` mapping in the document, by full name."""
    found: dict[str, dict[str, Any]] = {}
    if not isinstance(doc, dict):
        return found
    for key, value in doc.items():
        if not isinstance(value, dict):
            continue
        name = f"{prefix}/{key}" if prefix else str(key)
        params = value.get("ros__parameters")
        if isinstance(params, dict):
            found[name] = params
        else:
            found.update(_find_nodes(value, name))
    return found


def _looks_like_filter(params: dict[str, Any]) -> bool:
    return any(key in params for key in _FILTER_HINTS)


def _nodes(doc: Any) -> dict[str, dict[str, Any]]:
    """Every node's parameter mapping by name (ROS 1 flat parameters: the node ``""``)."""
    nodes = _find_nodes(doc)
    if not nodes and isinstance(doc, dict):
        # ROS 1: flat parameters, or one level of node name.
        if _looks_like_filter(doc):
            nodes = {"": doc}
        else:
            nodes = {str(k): v for k, v in doc.items() if isinstance(v, dict)}
    return nodes


def filter_node_names(path: str | Path) -> list[str]:
    """The names of the robot_localization filter nodes a YAML file holds, in file order
    (``[""]`` for ROS 1 flat parameters)."""
    path = Path(path)
    nodes = _nodes(load_yaml(path, "parameter file"))
    return [name for name, params in nodes.items() if _looks_like_filter(params)]


def _select(doc: Any, path: Path, node: str | None) -> tuple[str, dict[str, Any]]:
    """The node name and its parameter mapping."""
    nodes = _nodes(doc)
    if node is not None:
        matches = [n for n in nodes if n == node or n.rsplit("/", 1)[-1] == node.strip("/")]
        if len(matches) != 1:
            raise InputError(
                f"no node {node!r} in the file; its nodes are: {', '.join(nodes) or 'none'}",
                path=path,
            )
        name = matches[0]
        if not _looks_like_filter(nodes[name]):
            raise InputError(f"node {name!r} is not a robot_localization filter node", path=path)
        return name, nodes[name]
    filters = [n for n, p in nodes.items() if _looks_like_filter(p)]
    if not filters:
        raise InputError(
            "not robot_localization filter parameters (no process_noise_covariance, "
            "odom0/imu0/pose0/twist0, world_frame… in any node)",
            path=path,
        )
    if len(filters) > 1:
        raise InputError(
            f"several filter nodes ({', '.join(filters)}); choose one with --node", path=path
        )
    return filters[0], nodes[filters[0]]


def _sensors(reader: _Reader, warnings: list[str]) -> tuple[SensorParams, ...]:
    default = _SENSOR_DEFAULTS
    no_gate: float = default["pose_rejection_threshold"]  # (the three gates' default)

    def threshold(key: str) -> float:
        value = reader.floating(key, no_gate)
        return no_gate if value is None else value

    sensors: list[SensorParams] = []
    for kind in SENSOR_KINDS:
        index = 0
        while f"{kind}{index}" in reader.params:
            name = f"{kind}{index}"
            topic = reader.string(name, "")
            if not topic:
                raise reader.error(name, "topic name is empty")
            config = reader.bools(f"{name}_config", STATE_SIZE)
            if config is None:
                warnings.append(f"{name}_config missing: the sensor fuses nothing")
                config = default["config"]
            differential = reader.boolean(f"{name}_differential", default["differential"])
            relative = reader.boolean(f"{name}_relative", default["relative"])
            if differential and relative:
                warnings.append(f"{name}: both _differential and _relative; using differential")
                relative = False
            single = threshold(f"{name}_rejection_threshold")
            pose_thr = threshold(f"{name}_pose_rejection_threshold")
            twist_thr = threshold(f"{name}_twist_rejection_threshold")
            if kind == "pose":
                pose_thr = single
            elif kind == "twist":
                twist_thr = single
            if not any(config):
                warnings.append(f"{name} ({topic}) is listed but all its config values are false")
            scale = reader.numbers(f"{name}_covariance_scale", (3,))
            covariance_scale = (
                default["covariance_scale"]
                if scale is None
                else (float(scale[0]), float(scale[1]), float(scale[2]))
            )
            remove_gravity = reader.boolean(
                f"{name}_remove_gravitational_acceleration",
                default["remove_gravitational_acceleration"],
            )
            accel_thr = threshold(f"{name}_linear_acceleration_rejection_threshold")
            make = functools.partial(
                SensorParams,
                name=name,
                kind=kind,
                topic=topic,
                config=config,
                differential=differential,
                relative=relative,
                pose_rejection_threshold=pose_thr,
                twist_rejection_threshold=twist_thr,
                acceleration_rejection_threshold=accel_thr,
                remove_gravitational_acceleration=remove_gravity,
                covariance_scale=covariance_scale,
            )
            sensors.append(reader.build(make))
            index += 1
    return tuple(sensors)


_KNOWN = (
    frozenset(_FLOATS) | frozenset(_BOOLS) | frozenset(_STRINGS) | frozenset(_MATRICES)
    | frozenset(_SIX) | {"world_frame", "initial_state", "control_config"} | _IGNORED
    | frozenset(_VINENAV_BOOLS)
)  # fmt: skip


def _unknown_keys(
    params: dict[str, Any], sensors: tuple[SensorParams, ...]
) -> list[tuple[str, str, str]]:
    """``(key, what, hint)`` for every key robot_localization would not read: what it is taken
    for, and the closest known key (``" (did you mean two_d_mode?)"`` or empty)."""
    names = {s.name for s in sensors}
    known = sorted(_KNOWN | names | {f"{n}_{x}" for n in names for x in _SENSOR_SUFFIXES})
    out = []
    for key in map(str, params):
        match = _SENSOR_KEY.match(key)
        if match:
            name = f"{match.group(1)}{match.group(2)}"
            suffix = match.group(3)
            if name in names and (suffix is None or suffix in _SENSOR_SUFFIXES):
                continue
            what = "unknown or orphan sensor parameter"
        elif key in _KNOWN:
            continue
        else:
            what = "unknown parameter"
        close = difflib.get_close_matches(key, known, n=1, cutoff=0.75)
        hint = f" (did you mean {close[0]}?)" if close else ""
        out.append((key, what, hint))
    return out


def read_rl_params(
    path: str | Path, node: str | None = None, *, strict: bool = False
) -> FilterParams:
    """Read the parameters of one robot_localization filter node from a YAML file.

    Args:
        path: the YAML file (ROS 2 ``ros__parameters`` layout or ROS 1 flat).
        node: the node name to use when the file holds several (``ekf_filter_node``…).
        strict: an unknown key is an error instead of a warning.

    Raises:
        InputError: unreadable file (a YAML syntax error names line and column), not
            robot_localization filter parameters, no such node, an unknown key with ``strict``,
            a parameter of the wrong type or size, a value :class:`FilterParams` refuses, or a
            negative variance (the key named in ``field``).
    """
    path = Path(path)
    doc = load_yaml(path, "parameter file")
    name, params = _select(doc, path, node)
    reader = _Reader(params, path)
    warnings: list[str] = []
    sensors = _sensors(reader, warnings)
    unknown = _unknown_keys(params, sensors)
    if strict and unknown:
        key, what, hint = unknown[0]
        raise reader.error(key, f"{what} '{key}'{hint}; --strict refuses it")
    warnings += [f"{what} '{key}' ignored{hint}" for key, what, hint in unknown]
    if not sensors:
        warnings.append("no odomN, poseN, twistN or imuN inputs configured")
    values: dict[str, Any] = {k: reader.floating(k, _DEFAULTS[k]) for k in _FLOATS}
    values |= {k: reader.boolean(k, _DEFAULTS[k]) for k in _BOOLS + _VINENAV_BOOLS}
    values |= {k: reader.string(k, _DEFAULTS[k]) for k in _STRINGS}
    values |= {k: reader.matrix(k) for k in _MATRICES}
    values["world_frame"] = reader.string("world_frame", "") or values["odom_frame"]
    for key in ("map_frame", "odom_frame", "base_link_frame", "base_link_frame_output",
                "world_frame"):  # fmt: skip
        values[key] = normalise_frame(values[key])  # '/odom' is 'odom', as tf2 has it
    _check_frames(reader, values, warnings)
    ukf_keys = [k for k in ("alpha", "kappa", "beta") if k in params]
    if ukf_keys and "filter_type" not in params:
        warnings.append(
            f"{', '.join(ukf_keys)} set but no filter_type: the EKF runs (robot_localization picks "
            "the filter by its node, ukf_localization_node; here add filter_type: ukf)"
        )
    values["initial_state"] = reader.numbers("initial_state", (STATE_SIZE,))
    control = reader.bools("control_config", 6)
    values["control_config"] = control if control is not None else _DEFAULTS["control_config"]
    for key in _SIX:
        six = reader.numbers(key, (6,))
        if six is not None:
            values[key] = tuple(float(v) for v in six)
    if "deceleration_limits" not in params and "acceleration_limits" in values:
        values["deceleration_limits"] = values["acceleration_limits"]
    if "deceleration_gains" not in params and "acceleration_gains" in values:
        values["deceleration_gains"] = values["acceleration_gains"]
    if values["use_control"] and not any(values["control_config"]):
        warnings.append("use_control is true but control_config has no true value: no control")
        values["use_control"] = False
    if values["smooth_lagged_data"] and values["history_length"] < 0:
        warnings.append("negative history_length: its absolute value is used")
        values["history_length"] = abs(values["history_length"])
    return reader.build(
        functools.partial(
            FilterParams, node=name, sensors=sensors, warnings=tuple(warnings), **values
        )
    )


def _check_frames(reader: _Reader, values: dict[str, Any], warnings: list[str]) -> None:
    """robot_localization's frame rules at start-up: map, odom and base_link frames (and
    ``base_link_frame_output``) distinct, else it stops; a world frame that is neither the map
    nor the odom frame is a warning here (the filter still runs; no transform is published)."""
    map_frame, odom_frame = values["map_frame"], values["odom_frame"]
    base, output = values["base_link_frame"], values["base_link_frame_output"]
    if len({map_frame, odom_frame, base}) != 3 or output in (map_frame, odom_frame):
        raise reader.error(
            "odom_frame",
            f"map_frame, odom_frame and base_link_frame (and base_link_frame_output) must be "
            f"distinct, got {map_frame!r}, {odom_frame!r}, {base!r}"
            + (f", {output!r}" if output else ""),
        )
    world = values["world_frame"]
    if world not in (map_frame, odom_frame):
        warnings.append(
            f"world_frame {world!r} is neither map_frame ({map_frame!r}) nor odom_frame "
            f"({odom_frame!r}): poses are fused in {world!r} and no transform can be published "
            "(vinenav node refuses it)"
        )


def tuned_params_text(
    path: str | Path,
    node: str | None,
    process_noise: Array,
    covariance_scales: dict[str, tuple[float, float, float]],
    comment: str,
) -> str:
    """The YAML of ``path`` with new noise parameters for one filter node.

    ``process_noise_covariance`` becomes ``process_noise`` (15, 15) (225 row-major numbers) and
    each ``<sensor>_covariance_scale`` in ``covariance_scales`` is set; everything else is kept
    (YAML comments are not: ``comment`` is written at the top, one ``#`` line per line).

    Raises:
        InputError: as :func:`read_rl_params`.
    """
    path = Path(path)
    read_rl_params(path, node)  # the same checks, the same node
    doc = load_yaml(path, "parameter file")
    _, params = _select(doc, path, node)
    Q = np.asarray(process_noise, dtype=np.float64).reshape(STATE_SIZE, STATE_SIZE)
    params["process_noise_covariance"] = [float(f"{v:.6g}") for v in Q.reshape(-1)]
    for name, scale in covariance_scales.items():
        params[f"{name}_covariance_scale"] = [float(f"{v:.6g}") for v in scale]
    header = "".join(f"# {line}\n".replace("# \n", "#\n") for line in comment.splitlines())
    body: str = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100)
    return header + body
