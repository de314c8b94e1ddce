"""``vinenav groundtruth``: reference trajectory from the 2-D LiDAR and reflective landmarks."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from vinenav.commands.common import Overwrite, console, reports_errors
from vinenav.recording import LIDAR_POSE_TOPIC, SIM_TOPICS


def register(app: typer.Typer) -> None:
    """Add the ``groundtruth`` command to ``app``."""

    @app.command("groundtruth")
    @reports_errors
    def groundtruth_command(
        bag: Annotated[Path, typer.Argument(help="ROS 1 or ROS 2 bag with the scans.")],
        method: Annotated[
            str,
            typer.Option(help="lsq: landmark map + least squares; thesis: the published method."),
        ] = "lsq",
        landmarks: Annotated[
            Path | None,
            typer.Option(
                "--landmarks",
                help="Map CSV id,x_m,y_m,radius_m (default BAG/landmarks.csv, else on the fly).",
            ),
        ] = None,
        intensity: Annotated[
            float, typer.Option(help="Reflective beams have an intensity above this.")
        ] = 1500.0,
        scan_topic: Annotated[
            str, typer.Option(help="sensor_msgs/LaserScan topic.")
        ] = SIM_TOPICS.scan,
        base_frame: Annotated[str, typer.Option(help="The robot's body frame.")] = "base_link",
        radius: Annotated[
            float | None,
            typer.Option(help="Landmark radius, m (default: the map's; 0.05 on the fly).", min=0.0),
        ] = None,
        initial_pose: Annotated[
            tuple[float, float, float] | None,
            typer.Option(
                help="Rough start X Y YAW (m, m, rad) in the map frame, to resolve symmetric "
                "layouts (default: the first GNSS fix when the bag has a datum)."
            ),
        ] = None,
        gnss_topic: Annotated[
            str, typer.Option(help="NavSatFix topic for the rough start.")
        ] = SIM_TOPICS.gnss,
        no_range_offset: Annotated[
            bool,
            typer.Option(
                "--no-range-offset",
                help="Do not estimate and remove the scanner's common range offset.",
            ),
        ] = False,
        tilt_sigma_deg: Annotated[
            float,
            typer.Option(
                help="Unmeasured roll/pitch of the robot, 1σ, degrees (the scanner sways by its "
                "height × this; added to the pose covariances).",
                min=0.0,
            ),
        ] = 1.0,
        smooth: Annotated[
            bool,
            typer.Option(
                "--smooth",
                help="Smooth the lsq poses with odometry (RTS); gaps stay gaps.",
            ),
        ] = False,
        odometry_topic: Annotated[
            str | None,
            typer.Option(help="nav_msgs/Odometry topic for --smooth (default: wheel odometry)."),
        ] = None,
        joint_states_topic: Annotated[
            str, typer.Option(help="Wheel JointState topic for --smooth.")
        ] = SIM_TOPICS.joint_states,
        tum: Annotated[Path | None, typer.Option("--tum", help="Write a TUM trajectory.")] = None,
        out_bag: Annotated[
            Path | None,
            typer.Option("--out-bag", help="Write poses with covariance to this rosbag2 folder."),
        ] = None,
        out_topic: Annotated[
            str, typer.Option(help="Topic of the poses in --out-bag.")
        ] = LIDAR_POSE_TOPIC,
        overwrite: Overwrite = False,
    ) -> None:
        """Ground truth of base_link in the map frame from reflectors seen by the 2-D LiDAR.

        Prints the scans used, the landmarks seen, the gaps (scans without a pose: never
        invented) and, for --method thesis, the published method's assumptions.
        """
        from rich.table import Table

        from vinenav.errors import InputError
        from vinenav.pipeline.groundtruth import (
            GroundTruthMethod,
            GroundTruthRequest,
            run_groundtruth,
        )

        try:
            chosen = GroundTruthMethod(method)
        except ValueError:
            raise InputError(f"unknown method '{method}' (lsq, thesis)", field="--method") from None
        request = GroundTruthRequest(
            bag=bag,
            method=chosen,
            landmarks_path=landmarks,
            intensity_threshold=intensity,
            scan_topic=scan_topic,
            base_frame=base_frame,
            radius_m=radius,
            initial_pose=initial_pose,
            gnss_topic=gnss_topic,
            range_offset=not no_range_offset,
            tilt_sigma_rad=math.radians(tilt_sigma_deg),
            smooth=smooth,
            odometry_topic=odometry_topic,
            joint_states_topic=joint_states_topic,
            tum_path=tum,
            out_bag=out_bag,
            out_topic=out_topic,
            overwrite=overwrite,
        )
        with console.status("reading scans…") as status:
            outcome = run_groundtruth(
                request, on_progress=lambda done: status.update(f"{done} scans read")
            )
        table = Table(title=f"groundtruth ({outcome.method})", title_justify="left")
        table.add_column("item")
        table.add_column("value", justify="right")
        table.add_row("scans", str(outcome.scans))
        table.add_row("scans with reflectors", str(outcome.scans_with_reflectors))
        for status_name, count in sorted(outcome.status_counts.items()):
            table.add_row(f"scans: {status_name}", str(count))
        table.add_row("poses", str(len(outcome.trajectory)))
        table.add_row("gaps", str(outcome.gaps))
        table.add_row("longest gap (s)", f"{outcome.longest_gap_s:.3f}")
        for ident, count in outcome.landmark_scans.items():
            table.add_row(f"landmark {ident} used in scans", str(count))
        table.add_row("associations rejected (χ² gate)", str(outcome.rejected_associations))
        if outcome.map_fit is not None:
            table.add_row("median χ²/dof", f"{outcome.map_fit.median_normalised_chi2:.3f}")
        console.print(table)
        console.print(f"landmark map: {outcome.map_source}", highlight=False)
        for note in outcome.notes:
            console.print(f"[yellow]note:[/yellow] {note}", highlight=False)
        for label, path in (("tum", outcome.tum_path), ("bag", outcome.out_bag)):
            if path is not None:
                console.print(f"{label}: {path}", highlight=False)
