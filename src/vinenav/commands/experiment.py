"""``vinenav experiment`` and ``vinenav sweep``: the whole pipeline, once or over a grid."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from vinenav.commands.common import Overwrite, console, progress_bar, reports_errors
from vinenav.errors import InputError

if TYPE_CHECKING:
    from vinenav.pipeline.experiment import ExperimentOutcome
    from vinenav.pipeline.recording_plan import RecordingPlan


def parse_settings(words: list[str] | None) -> dict[str, Any]:
    """``key=value`` pairs (values parsed as YAML scalars: ``3``, ``0.5``, ``true``, ``text``);
    an empty value of a topic role (``topics.ground_truth=``) is ``""``: the robot has no such
    sensor."""
    import yaml

    out: dict[str, Any] = {}
    for word in words or []:
        key, sep, value = word.partition("=")
        if not sep or not key:
            raise InputError(f"expected KEY=VALUE, got {word!r}", field="--set")
        if key.strip().startswith("topics.") and not value.strip():
            out[key.strip()] = ""
            continue
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise InputError(
                f"{word!r}: the value is not a YAML scalar or list ({problem})", field="--set"
            ) from None
    return out


def parse_seeds(text: str) -> list[int]:
    """``0..49`` (inclusive), ``3,5,8`` or ``7``."""
    try:
        if ".." in text:
            first, last = (int(v) for v in text.split("..", 1))
            if last < first:
                raise ValueError
            return list(range(first, last + 1))
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(
            f"expected seeds like 0..49 or 1,2,3, got {text!r}", field="--seeds"
        ) from None


def _experiment_config(
    experiment: Path | None,
    bag: Path | None,
    seed: int | None,
    settings: list[str] | None,
    robot: Path | None = None,
    reference: Path | None = None,
) -> Any:
    from vinenav.pipeline.experiment_config import (
        DEFAULT_EXPERIMENT,
        apply_settings,
        load_experiment,
    )
    from vinenav.pipeline.robot_config import is_shipped_name

    if bag is not None and seed is not None:
        raise InputError(
            "the seed is the simulator's; a recording (--bag) has none: drop --seed",
            field="--seed",
        )
    path = experiment or DEFAULT_EXPERIMENT
    config = load_experiment(path)
    extra = parse_settings(settings)
    if bag is not None:
        extra |= {"bag": str(bag.resolve()), "scenario": None}
        if experiment is None:  # the default experiment's robot is the simulator's
            extra["robot"] = None
            extra.setdefault("name", bag.stem or bag.resolve().name)  # not 'thesis_replica'
    if robot is not None:
        extra["robot"] = str(robot if is_shipped_name(robot) else robot.resolve())
    if reference is not None:
        extra["reference"] = str(reference.resolve())
    if seed is not None:
        extra["seed"] = seed
    return apply_settings(config, extra) if extra else config


def _experiment_words(words: list[str]) -> tuple[Path | None, list[Any]]:
    """The experiment YAML (at most one) and the ``--static-tf`` groups of the words."""
    from vinenav.pipeline.static_tf import split_static_tf_words

    rest, transforms = split_static_tf_words(words)
    unknown = [w for w in rest if w.startswith("-")]
    if unknown:
        raise InputError(f"no such option {unknown[0]!r}", field=unknown[0])
    if len(rest) > 1:
        raise InputError(f"one experiment YAML at most, got {' '.join(rest)}", field="EXPERIMENT")
    return (Path(rest[0]) if rest else None), transforms


def register(app: typer.Typer) -> None:
    """Add ``experiment`` and ``sweep`` to the CLI."""
    register_experiment(app)
    register_sweep(app)


def register_experiment(app: typer.Typer) -> None:
    """Add ``experiment`` to the CLI."""

    @app.command(
        "experiment",
        context_settings={"ignore_unknown_options": True},
        epilog="--static-tf PARENT CHILD X Y Z YAW PITCH ROLL (repeatable): a fixed transform "
        "T_parent_child in static_transform_publisher's words (metres, radians), as in `vinenav "
        "fuse`; it wins over the recording's /tf_static and the robot description's.",
    )
    @reports_errors
    def experiment_command(
        words: Annotated[
            list[str] | None,
            typer.Argument(
                help="Experiment YAML (default: configs/experiments/thesis_replica.yaml), and "
                "--static-tf groups.",
                metavar="[EXPERIMENT.yaml]",
            ),
        ] = None,
        bag: Annotated[
            Path | None,
            typer.Option(help="Run on this recording (ROS 1 or 2) instead of simulating."),
        ] = None,
        out: Annotated[
            Path,
            typer.Option(help="Report folder (built beside, moved into place when complete)."),
        ] = Path("experiment_out"),
        seed: Annotated[
            int | None, typer.Option(help="Simulation seed (not with --bag: a recording has none).")
        ] = None,
        settings: Annotated[
            list[str] | None,
            typer.Option("--set", help="Override a setting: --set duration_s=5 (repeatable)."),
        ] = None,
        robot: Annotated[
            Path | None,
            typer.Option(
                help="Robot description YAML (topics by role, mounts, filters), or a shipped "
                "one by name: husky_sim, jackal_test2, husky_gnss_template. Without it every "
                "role is detected from the recording's message types; --set topics.ROLE=TOPIC "
                "names one (it must be in the recording; an empty TOPIC: no such sensor)."
            ),
        ] = None,
        reference: Annotated[
            Path | None,
            typer.Option(
                help="TUM trajectory to score against when the recording has no truth (on the "
                "recording's clock: it must overlap it in time)."
            ),
        ] = None,
        overwrite: Overwrite = False,
    ) -> None:
        """Run the thesis experiment end to end (or yours): simulate, odometries, filters, LiDAR
        ground truth, scores against the truth and the LiDAR reference, and an HTML report.

        On your own recording (``--bag``): each sensor role (wheel_odom or joint_states, imu,
        gnss, rgb/depth/camera_info, scan) takes the topic the ``--robot`` description names,
        else the only topic of its message type. The plan (role -> topic -> stages, and why a
        stage is skipped) is printed before anything runs. Without a robot's own filters the
        dual-EKF pattern runs: ``ekf_local`` (odom: wheels + IMU) and ``ekf_global`` (map:
        wheels + IMU + GNSS). Estimates are scored against the truth, a ``--reference`` file,
        RTK-fixed GNSS, all GNSS fixes (a weak reference), or nothing: the report says which.
        Estimates computed elsewhere are scored beside the filters: ``--set
        estimates.NAME.topic=/odometry/filtered`` (a pose topic of the recording), ``--set
        estimates.NAME.file=FILE`` (TUM, KITTI, EuRoC; with ``.topic``, a pose topic of a bag).

        Poses are paired by nearest stamp within ``t_max_diff_s`` (0.02 s unless ``--set
        t_max_diff_s=...``; `vinenav evaluate` defaults to evo's 0.01 s, so the same files may
        give slightly different scores there); the report and ``summary.json`` give the window
        and every score's number of pairs n.

        Stage results are cached in ``$VINENAV_CACHE`` (default ``~/.cache/vinenav``), so a
        re-run redoes only what changed; the cache keeps within ``$VINENAV_CACHE_MAX_GB``
        (default 20; ``inf``: no limit) by removing the results used longest ago (never one
        used in the last hour), and says so.
        """
        from vinenav.pipeline.experiment import ExperimentRequest, run_experiment

        experiment, transforms = _experiment_words(words or [])
        config = _experiment_config(experiment, bag, seed, settings, robot, reference)
        if transforms:
            config = config.model_copy(
                update={"static_transforms": [*config.static_transforms, *transforms]}
            )
        with progress_bar(*_columns()) as progress:
            task = progress.add_task("experiment", total=None)

            def on_stage(stage: str, status: str, seconds: float) -> None:
                progress.update(task, description=f"{stage}: {status}")
                if status != "running":
                    console.print(f"  {stage:<14} {status:<8} {seconds:7.1f} s", highlight=False)

            def on_plan(plan: RecordingPlan) -> None:
                for line in plan.lines():
                    console.print(line, highlight=False, markup=False)

            outcome = run_experiment(
                ExperimentRequest(
                    config=config,
                    out_dir=out,
                    overwrite=overwrite,
                    inputs=tuple(p for p in (experiment,) if p is not None),
                ),
                on_stage=on_stage,
                on_plan=on_plan,
            )
        print_summary(outcome)
        for note in outcome.notes:
            console.print(f"[yellow]note:[/yellow] {note}", highlight=False)
        if outcome.cache_note is not None:
            console.print(f"cache: {outcome.cache_note}", highlight=False)
        console.print(f"report: {outcome.report_path}", highlight=False)


def print_summary(outcome: ExperimentOutcome) -> None:
    """ATE RMSE of every estimate against every reference (primary alignment)."""
    from rich.table import Table

    result = outcome.result
    references = result.references()
    if not references:
        console.print("nothing was scored: no reference and no filter ran", highlight=False)
        return
    named = outcome.plan.reference_name if outcome.plan is not None else ""
    kind = f"{result.reference} ({named})" if named else result.reference
    title = f"ATE RMSE (m), {result.primary_alignment} alignment, reference: {kind}"
    if result.reference == "none":
        title = (f"no ground truth: difference (m, RMSE after {result.primary_alignment} "
                 f"alignment) from {references[0]}, not an error")  # fmt: skip
    if result.t_max_diff_s is not None:
        title += f"; n = poses paired within t_max_diff_s = {result.t_max_diff_s:g} s"
    console.print(title, highlight=False)  # (a table title would wrap at the table's width)
    table = Table()
    table.add_column("estimate")
    for reference in references:
        table.add_column(result.key_of(reference), justify="right")
    for name in result.estimates:
        scores = [result.primary(name, reference) for reference in references]
        cells = ["–" if s is None else f"{s.ate['rmse']:.4f} (n={s.n})" for s in scores]
        table.add_row(name, *cells)
    console.print(table)


def register_sweep(app: typer.Typer) -> None:
    """Add ``sweep`` to the CLI."""

    @app.command("sweep")
    @reports_errors
    def sweep_command(
        experiment: Annotated[Path, typer.Argument(help="Experiment YAML.")],
        seeds: Annotated[str, typer.Option(help="Seeds: 0..49, or 1,2,3.")] = "0..7",
        settings: Annotated[
            list[str] | None,
            typer.Option("--set", help="Override a setting for every run (repeatable)."),
        ] = None,
        scheduler: Annotated[
            str | None,
            typer.Option(help="Dask scheduler address (default: a local cluster here)."),
        ] = None,
        workers: Annotated[int, typer.Option(help="Local cluster processes.", min=1)] = 2,
        out: Annotated[
            Path,
            typer.Option(help="Sweep folder (built beside, moved into place when complete)."),
        ] = Path("sweep_out"),
        overwrite: Overwrite = False,
    ) -> None:
        """Run an experiment over many seeds on Dask and aggregate ATE with 95 % intervals."""
        from rich.table import Table

        from vinenav.pipeline.sweep import SweepRequest, run_sweep

        config = _experiment_config(experiment, None, None, settings)
        request = SweepRequest(
            config=config,
            seeds=parse_seeds(seeds),
            out_dir=out,
            scheduler=scheduler,
            workers=workers,
            overwrite=overwrite,
            inputs=(experiment,),
        )
        with progress_bar(*_columns()) as progress:
            task = progress.add_task("sweep", total=len(request.seeds))
            outcome = run_sweep(
                request, on_done=lambda done, total: progress.update(task, completed=done)
            )
        table = Table(title=f"ATE RMSE over {len(outcome.runs)} seeds (m)", title_justify="left")
        for column in ("estimate", "reference", "mean", "95 % CI", "n"):
            table.add_column(
                column, justify="left" if column in ("estimate", "reference") else "right"
            )
        for name, by_key in outcome.aggregate.items():
            for key, s in by_key.items():
                table.add_row(
                    name,
                    key,
                    f"{s['mean']:.4f}",
                    f"{s['ci95_low']:.4f}–{s['ci95_high']:.4f}",
                    str(s["n_runs"]),
                )
        console.print(table)
        console.print(f"report: {outcome.report_path}", highlight=False)


def _columns() -> tuple[Any, ...]:
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

    return (TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn())
