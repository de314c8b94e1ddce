"""``vinenav node``: the robot_localization YAML and command-line transforms → a checked setup.

Everything that can be wrong with the configuration is found here, before ROS starts: the same
parameter reading as ``vinenav fuse`` (:func:`vinenav.pipeline.fuse.localizer_config_from_params`),
and with ``publish_tf`` robot_localization's frame rules (:func:`vinenav.stream.core.check_frames`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from vinenav.errors import InputError
from vinenav.io.rl_params import read_rl_params
from vinenav.pipeline.fuse import localizer_config_from_params
from vinenav.stream.core import NodeSetup, check_frames
from vinenav.types import StaticTransform


@dataclass(frozen=True)
class NodeRequest:
    """What the live node runs.

    Attributes:
        params_path: robot_localization parameter YAML (ROS 1 flat or ROS 2 layout).
        node: the node of the YAML to use when it holds several.
        static_transforms: ``T_parent_child`` given by the user (``/tf_static`` adds more).
        rl_differential_covariance, rl_ukf_correction: as ``vinenav fuse``'s options.
        strict: unknown keys in the YAML are errors instead of warnings.
    """

    params_path: Path
    node: str | None = None
    static_transforms: Sequence[StaticTransform] = ()
    rl_differential_covariance: bool = False
    rl_ukf_correction: bool = False
    strict: bool = False


def prepare_node(request: NodeRequest) -> NodeSetup:
    """The node's setup from its request.

    Raises:
        InputError: bad parameters (see :func:`~vinenav.io.rl_params.read_rl_params`) or no
            sensor configured.
        StreamConfigError: with ``publish_tf``, frames robot_localization refuses.
    """
    params = read_rl_params(request.params_path, request.node, strict=request.strict)
    config = localizer_config_from_params(
        params, request.rl_differential_covariance, request.rl_ukf_correction
    )
    if not config.sensors:
        raise InputError("no sensor inputs configured", path=request.params_path)
    if params.publish_tf:
        check_frames(config)
    name = Path(request.params_path).name
    return NodeSetup(
        config=config,
        transforms=tuple(request.static_transforms),
        publish_tf=params.publish_tf,
        warnings=tuple(f"{name}: {warning}" for warning in params.warnings),
    )
