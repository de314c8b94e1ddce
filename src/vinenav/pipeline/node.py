"""``vinenav node``: the robot_localization YAML and command-line transforms → a checked setup.

Everything that can be wrong with the configuration is found here, before ROS starts: the same
parameter reading as ``vinenav fuse`` (:func:`vinenav.io.rl_params.read_rl_params`, giving the
:class:`~vinenav.filter_params.FilterParams` the stream core runs), and with ``publish_tf``
robot_localization's frame rules (:func:`vinenav.stream.core.check_frames`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from vinenav.errors import InputError
from vinenav.filter_params import FilterParams
from vinenav.io.rl_params import filter_node_names, read_rl_params
from vinenav.stream.core import NodeSetup, check_frames
from vinenav.types import StaticTransform


@dataclass(frozen=True)
class NodeRequest:
    """What the live node runs.

    Attributes:
        params_path: robot_localization parameter YAML (ROS 1 flat or ROS 2 layout).
        nodes: the filter nodes of the YAML to run (none: every filter node it holds).
        static_transforms: ``T_parent_child`` given by the user (``/tf_static`` adds more).
        rl_differential_covariance, rl_ukf_correction: as ``vinenav fuse``'s options.
        strict: unknown keys in the YAML are errors instead of warnings.
    """

    params_path: Path
    nodes: Sequence[str] = ()
    static_transforms: Sequence[StaticTransform] = ()
    rl_differential_covariance: bool = False
    rl_ukf_correction: bool = False
    strict: bool = False


def prepare_node(request: NodeRequest) -> NodeSetup:
    """The node's setup from its request.

    Raises:
        InputError: bad parameters (see :func:`~vinenav.io.rl_params.read_rl_params`), a filter
            without sensors, or two filters reading one topic as different message types.
        StreamConfigError: with ``publish_tf``, frames robot_localization refuses.
    """
    names = list(request.nodes) or filter_node_names(request.params_path)
    filters: list[FilterParams] = []
    warnings: list[str] = []
    kinds: dict[str, str] = {}
    file_name = Path(request.params_path).name
    candidates: list[str | None] = list(names) if names else [None]
    for name in candidates:
        params = replace(
            read_rl_params(request.params_path, name or None, strict=request.strict),
            rl_differential_covariance=request.rl_differential_covariance,
            rl_ukf_correction=request.rl_ukf_correction,
        )
        if not params.sensors:
            raise InputError(f"{params.node or 'the node'}: no sensor inputs configured",
                             path=request.params_path)  # fmt: skip
        for sensor in params.sensors:
            if kinds.setdefault(sensor.topic, sensor.kind) != sensor.kind:
                raise InputError(
                    f"topic {sensor.topic} is read as {kinds[sensor.topic]} and as {sensor.kind}",
                    path=request.params_path,
                )
        if params.publish_tf:
            check_frames(params)
        filters.append(params)
        prefix = f"{file_name}: {params.node}: " if len(names) > 1 else f"{file_name}: "
        warnings += [prefix + warning for warning in params.warnings]
    return NodeSetup(
        filters=tuple(filters),
        transforms=tuple(request.static_transforms),
        warnings=tuple(warnings),
    )
