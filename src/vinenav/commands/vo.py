"""``vinenav vo``: RGB-D visual odometry (frame-to-map) of a bag or a TUM RGB-D folder."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from vinenav.commands.common import (
    Overwrite,
    console,
    exit_interrupted,
    progress_bar,
    reports_errors,
)
from vinenav.recording import SIM_TOPICS, VO_ODOM_TOPIC

if TYPE_CHECKING:
    from vinenav.pipeline.vo import VoOutcome

FEATURE_CHOICES = ("gftt-brief", "gftt-orb", "orb", "sift", "akaze", "brisk")


def register(app: typer.Typer) -> None:
    """Add ``vo`` to the CLI."""

    @app.command("vo")
    @reports_errors
    def vo_command(
        input_path: Annotated[
            Path, typer.Argument(help="ROS 1/2 bag or TUM RGB-D folder.", metavar="INPUT")
        ],
        features: Annotated[
            str,
            typer.Option(help=f"Detector/descriptor: {', '.join(FEATURE_CHOICES)}."),
        ] = "gftt-brief",
        camera: Annotated[
            tuple[float, float, float, float] | None,
            typer.Option(
                help="Intrinsics FX FY CX CY in pixels (overrides CameraInfo; TUM folders "
                "default to 525 525 319.5 239.5).",
            ),
        ] = None,
        distortion: Annotated[
            tuple[float, float, float, float, float] | None,
            typer.Option(help="Plumb-bob K1 K2 T1 T2 K3 going with --camera."),
        ] = None,
        tum: Annotated[
            Path | None, typer.Option("--tum", help="Write base_link poses as a TUM file.")
        ] = None,
        out_bag: Annotated[
            Path | None,
            typer.Option("--out-bag", help="Write nav_msgs/Odometry to this rosbag2 folder."),
        ] = None,
        rolling_shutter: Annotated[
            str,
            typer.Option(
                help="Rolling-shutter readout, first to last row, as a fraction of the frame "
                "interval: a number in [0, 1] (0: global shutter) when it is known, or 'auto' to "
                "estimate it online from the tracked frames.",
                metavar="READOUT|auto",
            ),
        ] = "0",
        depth_noise: Annotated[
            float,
            typer.Option(
                help="Depth noise k of the sensor, sigma = k z^2 in metres, used to smooth each "
                "keypoint's depth over its 3x3 neighbours (0: no smoothing; 0.01 is a D435, "
                "about 0.0019 a Kinect v1).",
                min=0.0,
            ),
        ] = 0.01,
        stats: Annotated[
            bool,
            typer.Option("--stats", help="Print timing percentiles, inliers and lost frames."),
        ] = False,
        colour_topic: Annotated[
            str, typer.Option("--color-topic", help="Colour image topic.")
        ] = SIM_TOPICS.colour,
        depth_topic: Annotated[
            str, typer.Option(help="Registered depth topic (16UC1 mm or 32FC1 m).")
        ] = SIM_TOPICS.depth,
        info_topic: Annotated[
            str, typer.Option(help="CameraInfo topic of the colour camera.")
        ] = SIM_TOPICS.camera_info,
        odom_topic: Annotated[
            str, typer.Option(help="Topic of the odometry written to --out-bag.")
        ] = VO_ODOM_TOPIC,
        base_frame: Annotated[str, typer.Option(help="Body frame of the output.")] = "base_link",
        odom_frame: Annotated[str, typer.Option(help="Fixed frame of the output.")] = "odom",
        association: Annotated[
            Path | None, typer.Option(help="TUM association file (rgb, depth per line).")
        ] = None,
        depth_factor: Annotated[
            float, typer.Option(help="TUM depth PNG counts per metre.", min=1e-9)
        ] = 5000.0,
        max_frames: Annotated[
            int | None, typer.Option(help="Stop after this many frames.", min=1)
        ] = None,
        overwrite: Overwrite = False,
    ) -> None:
        """Frame-to-map RGB-D visual odometry (RTAB-Map F2M style) with covariances.

        Prints the number of frames tracked and lost; --stats adds per-frame timing
        percentiles, inlier counts and the input frames rejected (missing depth, size
        mismatch, duplicate stamps).
        """
        from rich.progress import BarColumn, MofNCompleteColumn, TextColumn

        from vinenav.errors import InputError
        from vinenav.odometry.visual.options import FeatureType, VoOptions
        from vinenav.pipeline.vo import VoRequest, VoTopics, run_vo

        if features not in FEATURE_CHOICES:
            raise InputError(
                f"unknown feature type '{features}' (choose {', '.join(FEATURE_CHOICES)})",
                field="--features",
            )
        if distortion is not None and camera is None:
            raise InputError("--distortion needs --camera", field="--distortion")
        estimate_readout = rolling_shutter == "auto"
        try:
            readout = 0.0 if estimate_readout else float(rolling_shutter)
        except ValueError:
            readout = math.nan
        if not 0.0 <= readout <= 1.0:
            raise InputError(
                f"--rolling-shutter must be 'auto' or a number in [0, 1], not '{rolling_shutter}'",
                field="--rolling-shutter",
            )
        request = VoRequest(
            input_path=input_path,
            options=VoOptions(
                features=FeatureType(features),
                rolling_shutter_readout=readout,
                estimate_readout=estimate_readout,
                depth_noise_per_m2=depth_noise,
            ),
            camera=camera,
            distortion=tuple(distortion) if distortion else (),
            topics=VoTopics(colour_topic, depth_topic, info_topic, odom_topic),
            tum_path=tum,
            out_bag=out_bag,
            association=association,
            depth_factor=depth_factor,
            base_frame=base_frame,
            odom_frame=odom_frame,
            max_frames=max_frames,
            overwrite=overwrite,
        )
        columns = (
            TextColumn("visual odometry"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[fps]} fps"),
        )
        with progress_bar(*columns) as progress:
            task = progress.add_task("vo", total=None, fps="-")
            clock = _Clock()

            def advance(done: int, total: int | None) -> None:
                progress.update(task, completed=done, total=total, fps=clock.fps(done))

            outcome = run_vo(request, on_progress=advance)
        print_outcome(outcome, stats)
        if outcome.interrupted:
            exit_interrupted(f"the outputs hold the {outcome.stats.frames} frames tracked")


class _Clock:
    """Frames per second since construction."""

    def __init__(self) -> None:
        self._start = time.perf_counter()

    def fps(self, done: int) -> str:
        elapsed = time.perf_counter() - self._start
        return f"{done / elapsed:.1f}" if elapsed > 0 else "-"


def print_outcome(outcome: VoOutcome, stats: bool) -> None:
    """The summary table, warnings and (with ``stats``) timing and inlier details."""
    from rich.table import Table

    s = outcome.stats
    for note in outcome.notes:
        console.print(f"note: {note}", highlight=False)
    for warning in outcome.warnings:
        console.print(f"[yellow]warning:[/yellow] {warning}", highlight=False)
    table = Table(title="visual odometry", title_justify="left")
    table.add_column("frames", justify="right")
    table.add_column("tracked", justify="right")
    table.add_column("lost", justify="right")
    table.add_column("re-initialised", justify="right")
    table.add_column("keyframes", justify="right")
    table.add_column("path (m)", justify="right")
    table.add_column("fps", justify="right")
    fps = s.frames / s.wall_s if s.wall_s > 0 else float("nan")
    table.add_row(
        str(s.frames), str(s.tracked), str(s.lost), str(s.reinitialised), str(s.keyframes),
        f"{outcome.trajectory.length_m:.3f}", f"{fps:.1f}",
    )  # fmt: skip
    console.print(table)
    if stats:
        timing = Table(title="per-frame time (ms)", title_justify="left")
        timing.add_column("stage")
        keys = next(iter(s.timing_ms.values())).keys()
        for key in keys:
            timing.add_column(key, justify="right")
        for stage, values in s.timing_ms.items():
            timing.add_row(stage, *(f"{values[k]:.1f}" for k in keys))
        console.print(timing)
        console.print(
            f"inliers: min {s.inliers['min']:.0f}, median {s.inliers['median']:.0f}, "
            f"mean {s.inliers['mean']:.1f}",
            highlight=False,
        )
        console.print(f"lost frames by reason: {s.lost_reasons or 'none'}", highlight=False)
        console.print(
            f"rolling-shutter readout of the last frame: {outcome.results[-1].readout:.3f}",
            highlight=False,
        )
        console.print(f"input: {s.input_counts}", highlight=False)
    for label, path in (("tum", outcome.tum_path), ("bag", outcome.out_bag)):
        if path is not None:
            console.print(f"{label}: {path}", highlight=False)
