"""The ``vinenav`` command line: one sub-command per stage, each parses, calls, prints."""

from __future__ import annotations

import importlib
import shlex
import sys
from collections.abc import Sequence
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from vinenav import __version__, interrupts
from vinenav.commands.common import (
    Overwrite,
    RlDifferentialCovariance,
    RlUkfCorrection,
    StrictParams,
    console,
    exit_interrupted,
    progress_bar,
    reports_errors,
)
from vinenav.errors import InputError, VinenavError
from vinenav.evaluation.alignment import AlignMethod
from vinenav.evaluation.association import AssociationMode
from vinenav.evaluation.evaluate import THESIS_RE_LENGTHS_M, EvaluationOptions
from vinenav.evaluation.pairs import DeltaUnit

if TYPE_CHECKING:
    from vinenav.pipeline.evaluate import EvaluateOutcome

app = typer.Typer(
    name="vinenav",
    help="Localization of a vineyard ground robot, and proof of how well it is localized.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    rich_markup_mode="markdown",  # docstring lines join into paragraphs; a blank line ends one
)
MULTI_VALUE_OPTIONS = ("--delta", "--re-lengths")


class TrajectoryFormat(StrEnum):
    """Trajectory file formats ``evaluate`` reads."""

    TUM = "tum"
    KITTI = "kitti"
    EUROC = "euroc"
    BAG = "bag"


def expand_multi_value(
    argv: Sequence[str], options: Sequence[str] = MULTI_VALUE_OPTIONS
) -> list[str]:
    """Turn ``--delta 0.5 1 1.5`` into ``--delta 0.5 --delta 1 --delta 1.5`` (click needs one value
    per flag); a value is taken while the next word parses as a number."""
    out: list[str] = []
    current: str | None = None
    for word in argv:
        if current is not None and _is_number(word):
            out.extend((current, word))
            continue
        current = None
        if word in options:
            current = word
            continue
        out.append(word)
    return out


def _is_number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def _positive_values(values: list[float] | None) -> list[float] | None:
    """Refuse a delta or length that is not a positive number (a usage error, exit 2)."""
    for value in values or []:
        if not value > 0.0 or value == float("inf"):
            raise typer.BadParameter(f"expected positive numbers, got {value:g}")
    return values


def _version(value: bool) -> None:
    if value:
        typer.echo(f"vinenav {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
) -> None:
    """vinenav: localization for a vineyard robot, scored like the SLAM community does."""


@app.command("evaluate")
@reports_errors
def evaluate_command(
    ref: Annotated[Path, typer.Argument(help="Reference (ground-truth) trajectory.")],
    est: Annotated[list[Path], typer.Argument(help="One or more estimated trajectories.")],
    fmt: Annotated[
        TrajectoryFormat | None,
        typer.Option("--format", help="File format of all inputs (default: detected per file)."),
    ] = None,
    topic: Annotated[
        str | None,
        typer.Option(help="Pose topic of the estimates in bags (Odometry, PoseStamped…)."),
    ] = None,
    ref_topic: Annotated[
        str | None, typer.Option(help="Pose topic of the reference bag (default: --topic).")
    ] = None,
    align: Annotated[
        AlignMethod, typer.Option(help="Alignment: se3, sim3, scale, posyaw (4-DoF), origin, none.")
    ] = AlignMethod.SE3,
    n_to_align: Annotated[
        int | None, typer.Option(help="Align on the first N associated poses only.", min=1)
    ] = None,
    t_max_diff: Annotated[
        float,
        typer.Option(
            help="Max stamp difference for association, seconds (evo's default 0.01; "
            "`vinenav experiment` uses its t_max_diff_s, 0.02 s by default). The number of "
            "pairs is the n of every score.",
            min=0.0,
        ),
    ] = 0.01,
    t_offset: Annotated[
        float, typer.Option(help="Added to the estimates' stamps before association, seconds.")
    ] = 0.0,
    one_to_one: Annotated[
        bool,
        typer.Option(help="Unique pairs, closest first (TUM associate.py) instead of nearest."),
    ] = False,
    delta: Annotated[
        list[float] | None,
        typer.Option(
            help="RPE deltas, > 0 (several allowed: --delta 0.5 1 1.5). Default: 1 frame.",
            callback=_positive_values,
        ),
    ] = None,
    delta_unit: Annotated[
        DeltaUnit, typer.Option(help="Unit of the RPE deltas: f (frames), m, rad, deg.")
    ] = DeltaUnit.FRAMES,
    all_pairs: Annotated[
        bool, typer.Option(help="RPE over all pairs instead of consecutive pairs.")
    ] = False,
    re_lengths: Annotated[
        list[float] | None,
        typer.Option(
            help="RE sub-trajectory lengths in metres, > 0 (default: the thesis' 0.5 1.0 1.5).",
            callback=_positive_values,
        ),
    ] = None,
    no_re: Annotated[bool, typer.Option("--no-re", help="Skip the sub-trajectory RE.")] = False,
    out: Annotated[
        Path | None, typer.Option(help="Folder for per-pose CSV, figures and index.html.")
    ] = None,
    json_path: Annotated[
        Path | None, typer.Option("--json", help="Write the statistics to this JSON file.")
    ] = None,
    overwrite: Overwrite = False,
) -> None:
    """Score estimated trajectories against a reference: ATE, RPE and RE (Zhang & Scaramuzza).

    Poses are associated by nearest stamp within --t-max-diff (evo's rule), the estimate is aligned
    (--align), and statistics (rmse, mean, median, std, min, max, sse, n) are printed per estimate.
    """
    # Imported here: each command pays only for its own dependencies (start-up time).
    from vinenav.pipeline.evaluate import EvaluateRequest, run_evaluate

    options = EvaluationOptions(
        align=align,
        n_to_align=n_to_align,
        t_max_diff=t_max_diff,
        t_offset_s=t_offset,
        association=AssociationMode.ONE_TO_ONE if one_to_one else AssociationMode.NEAREST,
        rpe_deltas=tuple(delta) if delta else (1.0,),
        rpe_unit=delta_unit,
        all_pairs=all_pairs,
        re_lengths_m=() if no_re else tuple(re_lengths or THESIS_RE_LENGTHS_M),
    )
    request = EvaluateRequest(
        ref_path=ref,
        est_paths=est,
        fmt=fmt.value if fmt else None,
        topic=topic,
        ref_topic=ref_topic,
        options=options,
        out_dir=out,
        json_path=json_path,
        command=shlex.join(["vinenav", *sys.argv[1:]]),
        overwrite=overwrite,
    )
    if console.is_terminal:
        with console.status("evaluating…") as status:
            outcome = run_evaluate(request, on_step=lambda msg: status.update(msg))
    else:  # rich draws no status off a terminal: not importing it saves start-up time
        outcome = run_evaluate(request)
    print_outcome(outcome)


def print_outcome(outcome: EvaluateOutcome) -> None:
    """One statistics table per estimate, then notes and where the outputs went."""
    from rich.table import Table

    for warning in outcome.warnings:
        console.print(f"[yellow]warning:[/yellow] {warning}", highlight=False)
    columns = ("rmse", "mean", "median", "std", "min", "max", "n")
    for name, summary in outcome.summary["estimates"].items():
        table = Table(title=f"{name} vs {outcome.ref.name}", title_justify="left")
        table.add_column("metric")
        for column in columns:
            table.add_column(column, justify="right")
        rows = [("ATE (m)", summary["ate"]), ("ATE rot (deg)", summary["ate_rot_deg"])]
        unit = outcome.summary["options"]["rpe_unit"]
        rows += [(f"RPE {k} {unit} (m)", v) for k, v in summary["rpe"].items()]
        rows += [(f"RE {k} m (m)", v) for k, v in summary["re"].items()]
        rows += [(f"RE {k} m (%)", v) for k, v in summary["re_pct"].items()]
        for label, stats in rows:
            table.add_row(label, *(_cell(stats[c]) for c in columns))
        console.print(table)
        for note in summary["notes"]:
            console.print(f"[yellow]note:[/yellow] {name}: {note}")
    if outcome.report_path is not None:
        console.print(f"report: {outcome.report_path}")


def _cell(value: float | int) -> str:
    return str(value) if isinstance(value, int) else f"{value:.6f}"


FUSE_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("messages", "messages", "messages read from the sensor's topic"),
    ("fused", "fused", "measurements the filter accepted; a message holds one measurement per "
     "part it feeds (pose, twist, acceleration), so an IMU message can count 2 or 3"),
    ("rejected", "gated", "measurements refused by the Mahalanobis gate (*_rejection_threshold)"),
    ("skipped", "unusable", "measurements with no usable value (all NaN/inf, or nothing "
     "configured survived the frame transform)"),
    ("stale", "older stamp", "messages dropped: stamp older than the sensor's previous one"),
    ("duplicate", "same stamp", "messages dropped: stamp equal to the sensor's previous one"),
    ("dropped_components", "NaN values", "NaN/inf values left out of otherwise used measurements"),
    ("fixed_variances", "fixed variances", "negative or huge (> 1e12) variances repaired"),
    ("late", "behind filter", "measurements stamped before the filter's time, fused without "
     "predicting (robot_localization does the same unless smooth_lagged_data)"),
)  # fmt: skip
"""``vinenav fuse``'s table: count key, column header, what it counts."""


@app.command(
    "fuse",
    context_settings={"ignore_unknown_options": True},
    epilog="--static-tf PARENT CHILD X Y Z YAW PITCH ROLL (repeatable): a fixed transform "
    "T_parent_child as static_transform_publisher takes it (metres, radians, angles in its "
    "order yaw pitch roll), e.g. --static-tf base_link imu_link 0 -0.3 0.52 -1.570796327 0 "
    "1.570796327. Transforms recorded on /tf_static are used too.\n\nThe table, per sensor: "
    + "; ".join(f"{header}: {text}" for _, header, text in FUSE_COLUMNS)
    + ".",
)
@reports_errors
def fuse_command(
    bags: Annotated[
        list[str],
        typer.Argument(
            help="ROS 1 or ROS 2 bags (read together in record order), --static-tf groups, and "
            "FROM:=TO topic remappings (a filter written for example/odom reads /odom with "
            "example/odom:=/odom, as for a ROS node).",
            metavar="BAG [BAG ...] [FROM:=TO ...]",
        ),
    ],
    params: Annotated[
        Path, typer.Option("--params", help="robot_localization parameter YAML (ROS 1 or 2).")
    ],
    node: Annotated[
        str | None, typer.Option(help="Node of the YAML to use when it holds several.")
    ] = None,
    tum: Annotated[
        Path | None, typer.Option("--tum", help="Write the filtered poses as a TUM file.")
    ] = None,
    out_bag: Annotated[
        Path | None,
        typer.Option("--out-bag", help="Write /odometry/filtered to this rosbag2 (MCAP) folder."),
    ] = None,
    final_pose: Annotated[
        bool, typer.Option("--final-pose", help="End with the line 'final_position x y z'.")
    ] = False,
    rl_differential_covariance: RlDifferentialCovariance = False,
    rl_ukf_correction: RlUkfCorrection = False,
    strict: StrictParams = False,
    overwrite: Overwrite = False,
) -> None:
    """Fuse bag sensor topics with a robot_localization EKF/UKF configuration.

    Prints per sensor how many messages were read and how many measurements were fused, gated
    and dropped (the columns are explained below). Ctrl-C or SIGTERM stops the run and writes
    the states filtered until then.
    """
    from rich.table import Table

    from vinenav.pipeline.fuse import FuseRequest, run_fuse
    from vinenav.pipeline.static_tf import static_transforms_from_words

    remap = tuple((word.split(":=", 1)[0], word.split(":=", 1)[1]) for word in bags if ":=" in word)
    for source, target in remap:
        if not source or not target:
            raise InputError(f"expected FROM:=TO with two topic names, got {source}:={target}")
    bag_paths, transforms = static_transforms_from_words([w for w in bags if ":=" not in w])
    request = FuseRequest(
        bag_paths=bag_paths,
        remap=remap,
        params_path=params,
        node=node,
        tum_path=tum,
        out_bag=out_bag,
        static_transforms=transforms,
        rl_differential_covariance=rl_differential_covariance,
        rl_ukf_correction=rl_ukf_correction,
        strict=strict,
        overwrite=overwrite,
    )
    with progress_bar() as progress:
        task = progress.add_task("fusing (bag seconds)", total=None)
        outcome = run_fuse(
            request,
            on_progress=lambda done, total: progress.update(task, completed=done, total=total),
        )
    for warning in outcome.warnings:
        console.print(f"[yellow]warning:[/yellow] {warning}", highlight=False)
    table = Table(title=f"{outcome.filter_type} {outcome.node}", title_justify="left")
    table.add_column("sensor")
    for _, header, _ in FUSE_COLUMNS:
        table.add_column(header, justify="right")
    for name, counts in outcome.counts.items():
        table.add_row(name, *(str(counts[key]) for key, _, _ in FUSE_COLUMNS))
    console.print(table)
    console.print(f"published states: {outcome.outputs}", highlight=False)
    for label, path in (("tum", outcome.tum_path), ("bag", outcome.out_bag)):
        if path is not None:
            console.print(f"{label}: {path}", highlight=False)
    if final_pose:
        if outcome.final_position is None:
            raise VinenavError("the filter produced no state (no usable measurement)")
        x, y, z = outcome.final_position
        typer.echo(f"final_position {x!r} {y!r} {z!r}")
    if outcome.interrupted:
        exit_interrupted(f"the outputs hold the {outcome.outputs} states filtered until then")


# Sub-commands of the other stages live in vinenav.commands.<module>; each module's
# register(app) adds them here (one line per module).
COMMAND_MODULES: tuple[str, ...] = (
    "frontends",
    "vo",
    "groundtruth",
    "simulate",
    "experiment",
    "tune",
    "node",
)
for _module in COMMAND_MODULES:
    importlib.import_module(f"vinenav.commands.{_module}").register(app)


TYPER_INTERRUPTED = 130
"""The exit code typer gives any interrupt that reaches it (outside a command's own handling)."""


def main(argv: Sequence[str] | None = None) -> None:
    """Console-script entry point (SIGTERM and SIGHUP are handled like Ctrl-C).

    A signal that arrives before a command has started (while the arguments are parsed) ends
    the program with ``128 + signal`` too: typer would say 130 whatever the signal."""
    from typer._click.exceptions import ClickException, NoArgsIsHelpError, UsageError

    interrupts.install()
    every_command = app.registered_commands
    try:
        args = expand_multi_value(sys.argv[1:] if argv is None else argv)
        # typer builds the parameters of every command it holds before it runs one (~20 ms):
        # it is handed only the one asked for, when the first word names one
        asked = [command for command in every_command if command.name in args[:1]]
        app.registered_commands = asked or every_command
        result = app(args=args, prog_name="vinenav", standalone_mode=False)
    except KeyboardInterrupt:
        raise SystemExit(interrupts.exit_code()) from None
    except NoArgsIsHelpError:
        app(args=args, prog_name="vinenav")  # the help, as typer shows it
        raise
    except UsageError as exc:  # bad words on the command line: one line, as any bad input
        command = exc.ctx.command_path if exc.ctx is not None else "vinenav"
        typer.echo(f"{command}: error: {exc.format_message()} (see '{command} --help')", err=True)
        raise SystemExit(exc.exit_code) from None
    except ClickException as exc:
        typer.echo(f"vinenav: error: {exc.format_message()}", err=True)
        raise SystemExit(exc.exit_code) from None
    finally:
        app.registered_commands = every_command
    code = result if isinstance(result, int) else 0
    if code == TYPER_INTERRUPTED and interrupts.interrupted():
        code = interrupts.exit_code()
    raise SystemExit(code)
