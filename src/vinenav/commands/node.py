"""``vinenav node``: the localizer live on ROS 1 (imports the ROS adapter only when it runs)."""

from __future__ import annotations

import signal
import sys
from pathlib import Path
from typing import Annotated

import typer

from vinenav import interrupts
from vinenav.commands.common import (
    RlDifferentialCovariance,
    RlUkfCorrection,
    StrictParams,
    console,
    reports_errors,
)
from vinenav.errors import InputError

REMAP = ":="


def register(app: typer.Typer) -> None:
    """Add ``node`` to ``app``."""

    @app.command(
        "node",
        context_settings={"ignore_unknown_options": True},
        epilog="ROS arguments: __name:=NAME, __ns:=NS, odometry/filtered:=TOPIC, "
        "/imu/data:=TOPIC… (rospy's remapping); ROS_MASTER_URI and ROS_NAMESPACE as for any "
        "node. --static-tf PARENT CHILD X Y Z YAW PITCH ROLL (repeatable) as for vinenav fuse; "
        "transforms published on /tf_static are used too.",
    )
    @reports_errors
    def node_command(
        params: Annotated[
            Path, typer.Option("--params", help="robot_localization parameter YAML (ROS 1 or 2).")
        ],
        words: Annotated[
            list[str] | None,
            typer.Argument(
                help="ROS remapping arguments (NAME:=VALUE) and --static-tf groups.",
                metavar="[ROS_ARGS] [--static-tf ...]",
            ),
        ] = None,
        node: Annotated[
            list[str] | None,
            typer.Option(
                help="Filter node of the YAML to run (repeatable; default: every filter node in "
                "it, each publishing NODE/odometry/filtered when there are several)."
            ),
        ] = None,
        wheel_params: Annotated[
            Path | None,
            typer.Option(
                help="Wheel odometry parameters (as vinenav wheel-odom --config): turn "
                "/wheel/joint_states into odometry/wheel in this node.",
            ),
        ] = None,
        navsat_params: Annotated[
            Path | None,
            typer.Option(
                help="navsat_transform parameters (as vinenav gnss --params): turn /gps/fix, "
                "with /imu/data's heading, into odometry/gps in this node.",
            ),
        ] = None,
        vo_params: Annotated[
            Path | None,
            typer.Option(
                help="Visual odometry parameters (topics, frames, vinenav vo's tracker settings; "
                "configs/husky_vo.yaml): turn the RGB-D topics into odometry/vo in this node, "
                "the tracker in a worker process.",
            ),
        ] = None,
        publish_on_measurement: Annotated[
            bool,
            typer.Option(
                "--publish-on-measurement",
                help="Publish odometry/filtered (and the transform) as each message is fused, "
                "in its callback, instead of at the next cycle of 'frequency' (the YAML key "
                "publish_on_measurement: true does the same per filter; a vinenav extension). "
                "The cycles still run at 'frequency' for robot_localization's sensor_timeout and "
                "predict_to_current_time predictions and publish only those.",
            ),
        ] = False,
        rl_differential_covariance: RlDifferentialCovariance = False,
        rl_ukf_correction: RlUkfCorrection = False,
        strict: StrictParams = False,
    ) -> None:
        """Run the filter live as a ROS 1 node, like robot_localization's ekf_localization_node.

        Subscribes to the YAML's odomN/imuN/poseN/twistN topics and set_pose; publishes
        odometry/filtered, the transform (publish_tf) and /diagnostics. Offers robot_localization's
        services: set_pose (robot_localization/SetPose), ~toggle
        (robot_localization/ToggleFilterProcessing: while off, measurements are ignored and the
        state holds, the output goes on) and ~enable (std_srvs/Empty, for disabled_at_startup).
        Stops on Ctrl-C, SIGTERM or SIGHUP through rospy's shutdown: exit code 0 once started,
        128 + signal (as any interrupted command) when the signal comes during start-up. With
        --wheel-params, --navsat-params and --vo-params it also runs the wheel, GNSS and visual
        odometry the filters read (the dual-EKF pattern with navsat_transform, in one process;
        the visual odometry's tracker in a worker process).
        """
        with interrupts.deferred():  # a signal inside a C extension's import is not a traceback
            from vinenav.pipeline.node import NodeRequest, prepare_node
            from vinenav.pipeline.static_tf import static_transforms_from_words

        rest, transforms = static_transforms_from_words(words or [])
        remaps = [str(w) for w in rest]
        for word in remaps:
            if REMAP not in word:
                raise InputError(
                    f"unexpected argument {word!r}: only ROS arguments (NAME:=VALUE) and "
                    "--static-tf groups are accepted"
                )
        setup = prepare_node(
            NodeRequest(
                params_path=params,
                nodes=tuple(node or ()),
                static_transforms=transforms,
                rl_differential_covariance=rl_differential_covariance,
                rl_ukf_correction=rl_ukf_correction,
                publish_on_measurement=publish_on_measurement,
                strict=strict,
                wheel_params=wheel_params,
                navsat_params=navsat_params,
                vo_params=vo_params,
            )
        )
        from vinenav.ros1 import ensure_ros_python

        ensure_ros_python()
        from vinenav.ros1.node import run_node

        end = run_node(setup, [sys.argv[0], *remaps])
        if end.signum is not None and not end.started:
            name = signal.Signals(end.signum).name
            typer.echo(f"vinenav: interrupted by {name} before the node started", err=True)
            raise typer.Exit(128 + end.signum)
        console.print(f"vinenav node: stopped ({end.reason})", highlight=False)
