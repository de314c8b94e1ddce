"""``vinenav wheel-odom`` and ``vinenav gnss``: odometry front-ends over recordings and logs."""

from __future__ import annotations

import math
from enum import StrEnum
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
from vinenav.recording import FILTERED_TOPIC, GNSS_ODOM_TOPIC, SIM_TOPICS, WHEEL_ODOM_TOPIC

if TYPE_CHECKING:
    from vinenav.io.gnss_fixes import LogStats

QUALITY_NAMES = {0: "invalid", 1: "single", 2: "dgps", 3: "pps", 4: "rtk fixed", 5: "rtk float",
                 6: "dead reckoning", 7: "manual", 8: "simulation", 9: "sbas"}  # fmt: skip


class Cartesian(StrEnum):
    """Cartesian frame of the GNSS conversion."""

    LOCAL = "local"
    UTM = "utm"


def register(app: typer.Typer) -> None:
    """Add ``wheel-odom`` and ``gnss`` to the CLI."""

    @app.command("wheel-odom")
    @reports_errors
    def wheel_odom_command(
        bag: Annotated[Path, typer.Argument(help="ROS 1 or ROS 2 bag with wheel joint states.")],
        out_bag: Annotated[
            Path | None, typer.Option("--out-bag", help="Write the odometry to this rosbag2.")
        ] = None,
        tum: Annotated[
            Path | None, typer.Option("--tum", help="Write the odometry poses as TUM.")
        ] = None,
        config: Annotated[
            Path | None,
            typer.Option("--config", help="Wheel YAML (default: Husky, configs/husky_wheel.yaml)."),
        ] = None,
        joint_topic: Annotated[
            str, typer.Option(help="sensor_msgs/JointState topic.")
        ] = SIM_TOPICS.joint_states,
        out_topic: Annotated[str, typer.Option(help="Odometry topic written.")] = WHEEL_ODOM_TOPIC,
        overwrite: Overwrite = False,
    ) -> None:
        """Wheel odometry (exact arc integration, skid-steer track) from joint states."""
        from rich.table import Table

        from vinenav.pipeline.frontends import WheelOdomRequest, run_wheel_odometry

        request = WheelOdomRequest(bag, out_bag, tum, config, joint_topic, out_topic, overwrite)
        with progress_bar() as progress:
            task = progress.add_task("wheel odometry (bag seconds)", total=None)
            outcome = run_wheel_odometry(
                request, lambda done, total: progress.update(task, completed=done, total=total)
            )
        table = Table(title="wheel odometry", title_justify="left")
        table.add_column("quantity")
        table.add_column("value", justify="right")
        final = outcome.final_position
        rows = [
            ("joint states", str(outcome.messages)),
            ("odometry published", str(outcome.published)),
            ("skipped (stale stamp or no data)", str(outcome.skipped)),
            ("duration (s)", f"{outcome.duration_s:.3f}"),
            ("distance travelled (m)", f"{outcome.distance_m:.3f}"),
            ("turned (deg)", f"{math.degrees(outcome.turned_rad):.1f}"),
            ("final x y (m)", "-" if final is None else f"{final[0]:.3f} {final[1]:.3f}"),
        ]
        for row in rows:
            table.add_row(*row)
        console.print(table)
        for label, path in (("bag", outcome.out_bag), ("tum", outcome.tum_path)):
            if path is not None:
                console.print(f"{label}: {path}", highlight=False)
        if outcome.interrupted:
            exit_interrupted(f"the outputs hold the {outcome.published} poses until then")

    @app.command("gnss")
    @reports_errors
    def gnss_command(
        source: Annotated[
            Path, typer.Argument(help="A bag (NavSatFix topic), an NMEA log or an RTKLIB .pos.")
        ],
        datum: Annotated[
            tuple[float, float, float] | None,
            typer.Option(help="Datum LAT LON ALT (deg, deg, m ellipsoidal): the world origin."),
        ] = None,
        datum_yaw: Annotated[
            float | None, typer.Option(help="ENU heading of the world x axis at --datum, rad.")
        ] = None,
        params: Annotated[
            Path | None,
            typer.Option("--params", help="navsat_transform parameter YAML (ROS 1 or 2)."),
        ] = None,
        tum: Annotated[
            Path | None, typer.Option("--tum", help="Write the GNSS positions as TUM.")
        ] = None,
        out_bag: Annotated[
            Path | None, typer.Option("--out-bag", help="Write the odometry to this rosbag2.")
        ] = None,
        cartesian: Annotated[
            Cartesian | None, typer.Option(help="Cartesian frame: local (ENU) or utm.")
        ] = None,
        reject_single: Annotated[
            bool, typer.Option("--reject-single", help="Drop single (non-RTK/DGPS) fixes.")
        ] = False,
        no_bag_datum: Annotated[
            bool, typer.Option("--no-bag-datum", help="Ignore the recording's metadata datum.")
        ] = False,
        fix_topic: Annotated[str, typer.Option(help="NavSatFix topic (bags).")] = SIM_TOPICS.gnss,
        imu_topic: Annotated[str, typer.Option(help="IMU topic for the heading.")] = SIM_TOPICS.imu,
        out_topic: Annotated[str, typer.Option(help="Odometry topic written.")] = GNSS_ODOM_TOPIC,
        overwrite: Overwrite = False,
        filtered: Annotated[
            Path | None,
            typer.Option(help="Bag of fused odometry: also write it as /gps/filtered lat/lon."),
        ] = None,
        filtered_topic: Annotated[
            str, typer.Option(help="Odometry topic of --filtered.")
        ] = FILTERED_TOPIC,
    ) -> None:
        """GNSS fixes to world-frame odometry with robot_localization navsat_transform semantics."""
        from rich.table import Table

        from vinenav.pipeline.frontends import GnssRequest, run_gnss

        request = GnssRequest(
            source=source,
            datum=datum,
            datum_yaw_rad=datum_yaw,
            params_path=params,
            tum_path=tum,
            out_bag=out_bag,
            fix_topic=fix_topic,
            imu_topic=imu_topic,
            out_topic=out_topic,
            log_fix_topic=fix_topic,
            use_bag_datum=not no_bag_datum,
            cartesian=None if cartesian is None else cartesian.value,
            reject_single=reject_single,
            overwrite=overwrite,
            filtered_bag=filtered,
            filtered_topic=filtered_topic,
        )
        with progress_bar() as progress:
            task = progress.add_task("gnss (seconds)", total=None)
            outcome = run_gnss(
                request, lambda done, total: progress.update(task, completed=done, total=total)
            )
        for warning in outcome.warnings:
            console.print(f"[yellow]warning:[/yellow] {warning}", highlight=False)
        table = Table(title=f"gnss ({outcome.kind})", title_justify="left")
        table.add_column("quantity")
        table.add_column("value", justify="right")
        table.add_row("fixes read", str(outcome.fixes))
        table.add_row("odometry published", str(outcome.published))
        for quality, count in outcome.qualities.items():
            table.add_row(f"  quality {quality} ({QUALITY_NAMES.get(quality, '?')})", str(count))
        for reason, count in outcome.rejected.items():
            table.add_row(f"  rejected: {reason.replace('_', ' ')}", str(count))
        if outcome.log_stats is not None:
            for label, value in _log_rows(outcome.log_stats):
                table.add_row(label, value)
        table.add_row("distance travelled (m)", f"{outcome.distance_m:.3f}")
        if outcome.filtered_fixes:
            table.add_row("/gps/filtered written", str(outcome.filtered_fixes))
        datum = outcome.datum
        text = "-" if datum is None else f"{datum[0]:.9f} {datum[1]:.9f} {datum[2]:.3f}"
        table.add_row(f"datum ({outcome.datum_source})", text)
        console.print(table)
        for label, path in (("bag", outcome.out_bag), ("tum", outcome.tum_path)):
            if path is not None:
                console.print(f"{label}: {path}", highlight=False)
        if outcome.interrupted:
            exit_interrupted(f"the outputs hold the {outcome.published} fixes converted until then")


def _log_rows(stats: LogStats) -> list[tuple[str, str]]:
    rows = [(f"  log: {kind}", str(n)) for kind, n in sorted(stats.sentences.items())]
    skipped = (("bad checksum", stats.bad_checksum), ("truncated", stats.truncated),
               ("not NMEA", stats.not_nmea), ("out of range", stats.out_of_range),
               ("without fix", stats.no_fix), ("malformed", stats.malformed))  # fmt: skip
    rows += [(f"  log skipped: {label}", str(n)) for label, n in skipped if n]
    rows += [("  log note", note) for note in stats.notes]
    return rows
