"""``vinenav simulate``: a Husky in vineyard rows, every sensor recorded to a rosbag2 (MCAP)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from vinenav.commands.common import (
    Overwrite,
    console,
    exit_interrupted,
    progress_bar,
    reports_errors,
)
from vinenav.errors import InputError
from vinenav.recording import TF_STATIC_TOPIC

MIN_RATE = 0.01


AUTO_RATE = "auto"


def _rate_value(text: str) -> float:
    """``--rate``'s number (simulated seconds per wall second).

    Raises:
        InputError: not a number of at least 0.01, nor ``auto``.
    """
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value >= MIN_RATE:
        raise InputError(f"expected a number >= {MIN_RATE:g} or auto, got {text!r}", field="rate")
    return value


def register(app: typer.Typer) -> None:
    """Add ``simulate`` to ``app``."""

    @app.command("simulate")
    @reports_errors
    def simulate_command(
        out: Annotated[
            Path, typer.Option("--out", help="rosbag2 directory to create (as ros2 bag -o).")
        ],
        scenario: Annotated[
            Path | None,
            typer.Argument(
                help="Scenario YAML (default: --preset thesis_straight).", metavar="SCENARIO.yaml"
            ),
        ] = None,
        preset: Annotated[
            str | None,
            typer.Option(
                help="Shipped scenario: thesis_straight, row_uturn, row_uturn_short, serpentine, "
                "gnss_outage."
            ),
        ] = None,
        seed: Annotated[
            int | None, typer.Option(help="Override the scenario's seed.", min=0)
        ] = None,
        duration: Annotated[
            float | None, typer.Option(help="Override the simulated duration, seconds.", min=0.001)
        ] = None,
        camera: Annotated[
            bool | None,
            typer.Option("--camera/--no-camera", help="Switch the RGB-D camera on or off."),
        ] = None,
        jobs: Annotated[
            int | None,
            typer.Option(
                help="Camera render processes (default: one per core, at most 3; 0: none).", min=0
            ),
        ] = None,
        live: Annotated[
            bool,
            typer.Option(
                "--live",
                help="Also publish every sensor on ROS 1 as it is made, with /clock, paced at "
                "real time (needs a roscore; ROS_MASTER_URI as for any node).",
            ),
        ] = False,
        rate: Annotated[
            str | None,
            typer.Option(
                help="With --live: simulated seconds per wall second (default 1), or auto: "
                "render ahead and publish at the pace the run delivers, at most real time, "
                "with /clock advancing evenly (for the camera, slower than real time here).",
                metavar="RATE|auto",
            ),
        ] = None,
        overwrite: Overwrite = False,
    ) -> None:
        """Simulate a Husky A200 driving a vineyard and record every sensor to a bag.

        Topics: /wheel/joint_states, /imu/data, /gps/fix, /scan, /camera/color/image_raw,
        /camera/aligned_depth_to_color/image_raw, /camera/color/camera_info,
        /ground_truth/odom, /tf_static; RUN/landmarks.csv and RUN/scenario.yaml beside them.
        Ctrl-C, SIGTERM or SIGHUP end the run early with a valid, shorter bag. With --live the
        same messages are published on ROS 1 (node vinenav_sim) as the bag is written, with
        /clock for nodes under /use_sim_time and /tf_static latched.
        """
        from rich.progress import BarColumn, TextColumn, TimeElapsedColumn
        from rich.table import Table

        from vinenav.pipeline.simulate import SimulateRequest, run_simulate

        request = SimulateRequest(
            out=out, scenario_path=scenario, preset=preset, seed=seed, duration_s=duration,
            camera=camera, jobs=jobs, overwrite=overwrite,
        )  # fmt: skip
        if rate is not None and not live:
            raise InputError("--rate paces a --live run; add --live", field="rate")
        smooth = rate == AUTO_RATE
        pace = 1.0 if rate is None or smooth else _rate_value(rate)
        publisher = None
        if live:
            from vinenav.pipeline.simulate import check_request
            from vinenav.ros1 import ensure_ros_python

            check_request(request)  # a bad scenario or output is one line before ROS starts
            ensure_ros_python()
            from vinenav.ros1.live import LivePublisher

            publisher = LivePublisher(rate=pace, smooth=smooth)
        started = time.perf_counter()
        columns = (TextColumn("simulating"), BarColumn(),
                   TextColumn("{task.completed:.1f} s simulated"),
                   TextColumn("RTF {task.fields[rtf]:.2f}"), TimeElapsedColumn())  # fmt: skip
        with progress_bar(*columns) as progress:
            task = progress.add_task("sim", total=None, rtf=0.0)

            def on_progress(done_s: float, total_s: float) -> None:
                wall = time.perf_counter() - started
                rtf = done_s / wall if wall > 0.0 else 0.0
                progress.update(task, completed=done_s, total=total_s, rtf=rtf)

            try:
                sinks = [] if publisher is None else [publisher]
                summary = run_simulate(request, on_progress=on_progress, sinks=sinks)
            except BaseException:
                if publisher is not None:
                    publisher.close(cancel=True)
                raise
            if publisher is not None:
                publisher.close(cancel=summary.interrupted)
        table = Table(title=f"recorded {summary.bag_path}", title_justify="left")
        table.add_column("topic")
        table.add_column("messages", justify="right")
        table.add_column("rate (Hz)", justify="right")
        for topic, count in sorted(summary.counts.items()):
            hz = (count - 1) / summary.duration_s if summary.duration_s > 0 else 0.0
            table.add_row(topic, str(count), "latched" if topic == TF_STATIC_TOPIC else f"{hz:.2f}")
        console.print(table)
        console.print(
            f"simulated {summary.duration_s:.2f} s in {summary.wall_s:.2f} s "
            f"(real-time factor {summary.real_time_factor:.2f})",
            highlight=False,
        )
        stats = None if publisher is None else publisher.pace
        if publisher is not None and stats is None:
            console.print(
                f"published {publisher.published} messages live at {publisher.rate:g}x real "
                f"time (at most {publisher.lag_s:.3f} s late)",
                highlight=False,
            )
        elif publisher is not None and stats is not None:
            console.print(
                f"published {publisher.published} messages live at the run's pace: "
                f"{stats.mean_rate:.3f}x real time on average ({stats.sim_s:.2f} s in "
                f"{stats.wall_s:.2f} s; rate {stats.min_rate:.3f}-{stats.max_rate:.3f} while "
                f"simulating, at most {stats.max_wall_gap_s:.3f} s between two messages)",
                highlight=False,
            )
        if summary.interrupted:
            exit_interrupted("the bag holds the run until then")
        if publisher is not None and publisher.cut:
            exit_interrupted("the bag is complete; the live run stopped before its end")
