"""``vinenav evaluate``: read a reference and estimates, evaluate each, write JSON/CSV/report."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vinenav.errors import InputError
from vinenav.evaluation.evaluate import EstimateEvaluation, EvaluationOptions, evaluate
from vinenav.io.trajectories import read_trajectory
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


@dataclass(frozen=True)
class EvaluateOutcome:
    """The trajectories read, their evaluations, the JSON-ready summary and the report's path."""

    ref: Trajectory
    estimates: list[Trajectory]
    evaluations: list[EstimateEvaluation]
    summary: dict[str, Any]
    report_path: Path | None


def unique_names(paths: Sequence[Path]) -> list[str]:
    """File stems as estimate names, with ``_2``, ``_3``… added where two stems coincide."""
    seen: dict[str, int] = {}
    names = []
    for path in paths:
        stem = path.stem or path.name
        seen[stem] = seen.get(stem, 0) + 1
        names.append(stem if seen[stem] == 1 else f"{stem}_{seen[stem]}")
    return names


def write_json_atomic(data: dict[str, Any], path: Path) -> None:
    """Write ``data`` as indented JSON to ``path`` via a temporary file and a rename.

    A path that exists but is not a regular file (``/dev/stdout``, a pipe) is written directly.
    """
    text = json.dumps(data, indent=1, allow_nan=False) + "\n"
    if path.exists() and not path.is_file():
        path.write_text(text, encoding="utf-8")
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        Path(tmp).replace(path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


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

    Raises:
        VinenavError: unreadable input or an evaluation that cannot be computed; nothing is
            written in that case.
    """
    step = on_step or (lambda _msg: None)
    if not request.est_paths:
        raise InputError("at least one estimate is needed", field="EST")
    step(f"reading {request.ref_path}")
    ref = read_trajectory(request.ref_path, request.fmt, topic=request.ref_topic or request.topic)
    estimates = []
    for path, name in zip(request.est_paths, unique_names(request.est_paths), strict=True):
        step(f"reading {path}")
        estimates.append(read_trajectory(path, request.fmt, topic=request.topic, name=name))
    evaluations = []
    for est in estimates:
        step(f"evaluating {est.name}")
        evaluations.append(evaluate(ref, est, request.options))
    summary = {
        "reference": ref.name,
        "options": options_summary(request.options),
        "estimates": {ev.name: ev.summary() for ev in evaluations},
    }
    report_path = None
    if request.out_dir is not None:
        # Imported here: matplotlib costs start-up time that a JSON-only run need not pay.
        from vinenav.report.figures import write_figures
        from vinenav.report.html import write_report
        from vinenav.report.tables import write_error_csvs

        out_dir = request.out_dir
        out_dir.mkdir(parents=True, exist_ok=True)
        step("writing per-pose errors (CSV)")
        write_error_csvs(evaluations, out_dir)
        step("drawing figures")
        figures = write_figures(ref, estimates, evaluations, out_dir)
        step("writing the report")
        report_path = write_report(
            out_dir,
            evaluations,
            figures,
            title=f"Trajectory evaluation against {ref.name}",
            ref_name=ref.name,
            options=request.options,
            command=request.command,
        )
    if request.json_path is not None:
        write_json_atomic(summary, request.json_path)
    return EvaluateOutcome(ref, estimates, evaluations, summary, report_path)
