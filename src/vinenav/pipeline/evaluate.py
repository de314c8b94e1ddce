"""``vinenav evaluate``: read a reference and estimates, evaluate each, write JSON/CSV/report."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vinenav.errors import InputError, TrajectoryFileWarning
from vinenav.evaluation.evaluate import EstimateEvaluation, EvaluationOptions, evaluate
from vinenav.io.trajectories import read_trajectory
from vinenav.names import unique_names
from vinenav.output_files import (
    Output,
    check_outputs,
    json_text,
    report_kind,
    staged_folder,
    write_text,
)
from vinenav.types import Trajectory


@dataclass(frozen=True)
class EvaluateRequest:
    """What to evaluate and where to put the results.

    Attributes:
        ref_path: reference trajectory file (or bag).
        est_paths: estimate files (or bags), one evaluation each.
        fmt: ``tum``, ``kitti``, ``euroc`` or ``bag`` for every file; ``None`` detects per file.
        topic: pose topic of the estimates when they are bags.
        ref_topic: pose topic of the reference bag (default: ``topic``).
        options: association, alignment and metric settings.
        out_dir: folder for CSV, figures and ``index.html`` (nothing written when ``None``).
        json_path: where to write the statistics as JSON (nothing written when ``None``).
        command: the command line, shown in the report.
        overwrite: replace existing outputs (see :mod:`vinenav.output_files`).
    """

    ref_path: Path
    est_paths: Sequence[Path]
    fmt: str | None = None
    topic: str | None = None
    ref_topic: str | None = None
    options: EvaluationOptions = field(default_factory=EvaluationOptions)
    out_dir: Path | None = None
    json_path: Path | None = None
    command: str | None = None
    overwrite: bool = False

    def outputs(self) -> list[Output]:
        """The files and folders this request writes."""
        return [
            Output("--out", self.out_dir, kind=report_kind("evaluate")),
            Output("--json", self.json_path, within="--out"),
        ]


@dataclass(frozen=True)
class EvaluateOutcome:
    """The trajectories read, their evaluations, the JSON-ready summary, the report's path and
    what the readers warned about (repeated stamps)."""

    ref: Trajectory
    estimates: list[Trajectory]
    evaluations: list[EstimateEvaluation]
    summary: dict[str, Any]
    report_path: Path | None
    warnings: list[str] = field(default_factory=list)


def options_summary(options: EvaluationOptions) -> dict[str, Any]:
    """The evaluation settings as JSON-ready values."""
    return {
        "align": options.align.value,
        "n_to_align": options.n_to_align,
        "t_max_diff_s": options.t_max_diff,
        "t_offset_s": options.t_offset_s,
        "association": options.association.value,
        "rpe_deltas": list(options.rpe_deltas),
        "rpe_unit": options.rpe_unit.value,
        "all_pairs": options.all_pairs,
        "pairs_from_reference": options.pairs_from_reference,
        "re_lengths_m": list(options.re_lengths_m),
    }


def run_evaluate(
    request: EvaluateRequest, on_step: Callable[[str], None] | None = None
) -> EvaluateOutcome:
    """Read, evaluate every estimate against the reference, then write the requested outputs.

    Args:
        request: inputs, options and outputs.
        on_step: called with a short description before each step (for progress display).

    The report folder is built beside ``out_dir`` and moved into place when complete.

    Raises:
        VinenavError: unreadable input, an evaluation that cannot be computed, or an output that
            exists (without ``overwrite``), is an input or cannot be written (checked first);
            nothing is written in that case.
    """
    step = on_step or (lambda _msg: None)
    if not request.est_paths:
        raise InputError("at least one estimate is needed", field="EST")
    check_outputs(
        request.outputs(), [request.ref_path, *request.est_paths], overwrite=request.overwrite
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", TrajectoryFileWarning)
        step(f"reading {request.ref_path}")
        ref_topic = request.ref_topic or request.topic
        ref = read_trajectory(request.ref_path, request.fmt, topic=ref_topic)
        estimates = []
        names = unique_names(path.stem or path.name for path in request.est_paths)
        for path, name in zip(request.est_paths, names, strict=True):
            step(f"reading {path}")
            estimates.append(read_trajectory(path, request.fmt, topic=request.topic, name=name))
    notes = [str(w.message) for w in caught if issubclass(w.category, TrajectoryFileWarning)]
    for other in caught:
        if not issubclass(other.category, TrajectoryFileWarning):
            warnings.warn_explicit(other.message, other.category, other.filename, other.lineno)
    evaluations = []
    for est in estimates:
        step(f"evaluating {est.name}")
        evaluations.append(evaluate(ref, est, request.options))
    summary = {
        "reference": ref.name,
        "options": options_summary(request.options),
        "estimates": {ev.name: ev.summary() for ev in evaluations},
    }
    summary_json = json_text(summary)  # refuse non-finite statistics before writing anything
    report_path = None
    if request.out_dir is not None:
        # Imported here: matplotlib costs start-up time that a JSON-only run need not pay.
        from vinenav.report.figures import write_figures
        from vinenav.report.html import write_report
        from vinenav.report.tables import write_error_csvs

        kind = report_kind("evaluate")
        with staged_folder(request.out_dir, kind=kind, replace=request.overwrite) as out_dir:
            step("writing per-pose errors (CSV)")
            write_error_csvs(evaluations, out_dir)
            step("drawing figures")
            figures = write_figures(ref, estimates, evaluations, out_dir)
            step("writing the report")
            page = write_report(
                out_dir,
                evaluations,
                figures,
                title=f"Trajectory evaluation against {ref.name}",
                ref_name=ref.name,
                options=request.options,
                command=request.command,
            )
        report_path = request.out_dir / page.name
    if request.json_path is not None:
        write_text(request.json_path, summary_json, replace=request.overwrite)
    return EvaluateOutcome(ref, estimates, evaluations, summary, report_path, notes)
