"""``vinenav tune``: a filter's process and measurement noise from a recording (no ground truth)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from vinenav.commands.common import Overwrite, console, reports_errors


def register(app: typer.Typer) -> None:
    """Add ``tune`` to ``app``."""

    @app.command("tune")
    @reports_errors
    def tune_command(
        bags: Annotated[
            list[Path], typer.Argument(help="Recording: ROS 1 or 2 bags, read together.")
        ],
        params: Annotated[
            Path, typer.Option("--params", help="robot_localization YAML to start from.")
        ],
        out: Annotated[Path, typer.Option("--out", help="Tuned YAML to write.")] = Path(
            "tuned.yaml"
        ),
        report: Annotated[
            Path | None,
            typer.Option(help="JSON report (default: OUT with the suffix .report.json)."),
        ] = None,
        node: Annotated[str | None, typer.Option(help="Node of the YAML to use.")] = None,
        scheduler: Annotated[
            str | None,
            typer.Option(help="Dask scheduler address (default: a local cluster here)."),
        ] = None,
        workers: Annotated[
            int, typer.Option(help="Local cluster processes (0: this process only).", min=0)
        ] = 2,
        rounds: Annotated[int, typer.Option(help="Search rounds at most.", min=1)] = 12,
        process_noise: Annotated[
            bool, typer.Option("--process-noise/--no-process-noise", help="Tune Q.")
        ] = True,
        measurement_noise: Annotated[
            bool,
            typer.Option(
                "--measurement-noise/--no-measurement-noise",
                help="Tune each sensor part's covariance scale.",
            ),
        ] = True,
        overwrite: Overwrite = False,
    ) -> None:
        """Tune the noise of a robot_localization filter by innovation likelihood.

        Every candidate is a filter run over the recording, scored by the log-likelihood of its
        innovations (Mehra 1970); candidates run in parallel on Dask. Writes the tuned YAML
        (process_noise_covariance, <sensor>_covariance_scale) and a report: NIS per sensor
        before and after, the likelihood trace, what changed, and ATE before and after when the
        recording has /ground_truth/odom.
        """
        from rich.table import Table

        from vinenav.pipeline.tune import TuneRequest, run_tune

        report_path = report if report is not None else out.with_suffix(".report.json")

        def on_round(entry: dict[str, Any]) -> None:
            console.print(
                f"round {entry['round']}: log-likelihood {entry['log_likelihood']:.1f} "
                f"({entry['tried']} runs)"
            )

        outcome = run_tune(
            TuneRequest(
                bag_paths=bags,
                params_path=params,
                out_params=out,
                report_path=report_path,
                node=node,
                scheduler=scheduler,
                workers=workers,
                max_rounds=rounds,
                process_noise=process_noise,
                measurement_noise=measurement_noise,
                overwrite=overwrite,
            ),
            on_round=on_round,
        )
        table = Table(title="NIS per sensor (mean / ideal, % inside the 95 % band)")
        for column in ("sensor", "before", "after"):
            table.add_column(column)
        for name, after in outcome.after.sensors.items():
            before = outcome.before.sensors.get(name)
            cells = [
                f"{s['mean_nis']:.2f} / {s['mean_dof']:.0f}, {s['in_band_pct']:.1f} %"
                if s is not None
                else "–"
                for s in (before, after)
            ]
            table.add_row(name, *cells)
        console.print(table)
        for name, factor in outcome.report["factors"].items():
            console.print(f"{name}: x{factor:.4g}")
        for key in ("before", "after"):
            if "ate_rmse_m" in outcome.report[key]:
                console.print(f"ATE RMSE {key}: {outcome.report[key]['ate_rmse_m']:.4f} m")
        console.print(f"wrote {out} and {report_path}")
