"""``vinenav experiment``: recording → odometries → filters → ground truth → scores → report.

Stages (each cached by content hash, see :mod:`.stage_cache`):

    simulate ─┬─ wheel ──┐
              ├─ gnss ───┼─ ekf_* (one per robot_localization YAML) ─┐
              ├─ vo ─────┘                                            ├─ evaluate ─ report
              └─ lidar_lsq, lidar_thesis (LiDAR ground truth) ────────┘

With a user's recording (``bag``) the ``simulate`` stage is replaced by the bag. The robot
description says which topic carries each role (:mod:`.experiment_setup`); the plan of what runs
on which topics, and why a stage is skipped, is made before anything runs and saved in
``summary.json``. Every estimate is scored against the reference (the simulator's true pose, a
given TUM file, RTK-fixed GNSS, all GNSS fixes, or none) and against the LiDAR references, with
every configured alignment (the first is the primary one).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vinenav.errors import EvaluationError, InputError
from vinenav.evaluation.alignment import AlignMethod
from vinenav.evaluation.evaluate import EstimateEvaluation, EvaluationOptions, evaluate
from vinenav.evaluation.intervals import degraded_intervals, max_error_inside
from vinenav.evaluation.result import EstimateScores, ExperimentResult, GnssDegraded, Score
from vinenav.io.rosbag.poses import read_pose_topic
from vinenav.io.rosbag.read import list_topics
from vinenav.io.trajectories import read_trajectory, read_tum, write_tum
from vinenav.odometry.gnss import FixQuality
from vinenav.output_files import (
    Output,
    check_outputs,
    report_kind,
    staged_folder,
    write_json,
    write_text,
)
from vinenav.pipeline.experiment_config import ExperimentConfig
from vinenav.pipeline.experiment_setup import (
    Setup,
    fix_qualities,
    plan_recording,
    reference_trajectory,
    resolve_setup,
)
from vinenav.pipeline.experiment_stages import (
    FRONT_END_FILES,
    StageCallback,
    StageRunner,
    completed,
    run_filters,
    run_front_ends,
    run_lidar,
)
from vinenav.pipeline.recording_plan import RecordingPlan
from vinenav.pipeline.stage_cache import StageCache, default_cache_dir, file_fingerprint
from vinenav.pipeline.stage_files import FILTERED, REFERENCE, SUMMARY_FILE
from vinenav.recording import SCENARIO_FILE, STAGES
from vinenav.types import Trajectory


@dataclass(frozen=True)
class ExperimentRequest:
    """An experiment to run and where to put its report.

    Attributes:
        config: the validated experiment.
        out_dir: the report folder; built beside its place and moved there when complete.
        overwrite: replace an existing ``out_dir`` written by an earlier experiment.
        inputs: files the user gave (the experiment YAML); never written over.
        cache_dir: stage cache (default ``$VINENAV_CACHE`` or ``~/.cache/vinenav``).
        write_report: draw the figures and the HTML page (a sweep keeps only the numbers).
    """

    config: ExperimentConfig
    out_dir: Path
    overwrite: bool = False
    cache_dir: Path | None = None
    write_report: bool = True
    inputs: tuple[Path, ...] = ()

    def outputs(self) -> list[Output]:
        """The folder this request writes."""
        return [Output("--out", self.out_dir, kind=report_kind("experiment"))]

    def input_paths(self) -> list[Path | None]:
        """Every file the run reads: the given inputs, the recording and the parameter files."""
        config = self.config
        scenario = config.scenario.path if config.scenario is not None else None
        robot = config.robot if config.robot is not None and config.robot.is_file() else None
        return [*self.inputs, config.bag, config.gnss_params, scenario, robot, config.reference,
                *config.filters.values(), *(e.file for e in config.estimates.values()),
                *resolve_setup(config).inputs()]  # fmt: skip


@dataclass
class ExperimentOutcome:
    """Everything measured, and where the report went."""

    result: ExperimentResult
    report_path: Path | None
    out_dir: Path
    stage_seconds: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    plan: RecordingPlan | None = None
    cache_note: str | None = None
    """What the stage cache removed to stay within its bound, if anything."""


def _deep_merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    merged = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _deep_merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def scenario_data(config: ExperimentConfig) -> dict[str, Any]:
    """The full scenario of a simulated experiment, with seed, duration, camera and overrides."""
    from vinenav.sim.presets import preset
    from vinenav.sim.scenario_files import load_scenario

    ref = config.scenario
    if ref is None:
        raise InputError("the experiment has no scenario", field="scenario")
    scenario = load_scenario(ref.path) if ref.path else preset(ref.preset or "thesis_straight")
    data = _deep_merge(scenario.model_dump(mode="json"), ref.overrides)
    data["seed"] = config.seed
    if config.duration_s is not None:
        data["duration_s"] = config.duration_s
    if config.camera is not None:
        data["sensors"]["camera"]["enabled"] = config.camera
    return data


def _simulate(run: StageRunner) -> Path:
    from vinenav.pipeline.simulate import SimulateRequest, run_simulate
    from vinenav.sim.scenario_files import scenario_from_dict

    data = scenario_data(run.config)
    scenario_from_dict(data, "experiment scenario")  # validate before anything runs

    def produce(folder: Path) -> None:
        path = folder / SCENARIO_FILE
        write_text(path, yaml.safe_dump(data, sort_keys=False))
        completed(run_simulate(SimulateRequest(out=folder / "run", scenario_path=path)))

    return run.stage("simulate", {"scenario": data}, [], produce) / "run"


def _trajectories(
    run: StageRunner,
    bag: Path,
    plan: RecordingPlan,
    folders: dict[str, Path],
    filters: list[str],
) -> tuple[dict[str, Trajectory], dict[str, Trajectory]]:
    """References (the plan's reference, LiDAR) and estimates, read from the stage folders
    (and the recording, for wheel odometry it carries), and the experiment's recorded
    estimates. Without any reference the first
    filter that ran is the base the others are compared with (differences, not errors)."""
    references: dict[str, Trajectory] = {}
    estimates: dict[str, Trajectory] = {}
    for name, folder in folders.items():
        default = REFERENCE if STAGES.is_lidar(name) else FILTERED
        path = folder / FRONT_END_FILES.get(name, default)
        if not path.is_file():
            run.notes.append(f"{name} produced no trajectory")
            continue
        target = references if STAGES.is_lidar(name) else estimates
        target[name] = read_tum(path, name=name)
    wheel = plan.planned(STAGES.wheel)
    if wheel is not None and wheel.runs and wheel.note:
        estimates[STAGES.wheel] = read_pose_topic(bag, wheel.inputs[0], name=STAGES.wheel)
    for name, source in run.config.estimates.items():
        if source.file is None:
            estimates[name] = read_pose_topic(bag, str(source.topic), name=name)
        else:
            estimates[name] = read_trajectory(source.file, topic=source.topic, name=name)
    reference = reference_trajectory(plan, run.config, bag, estimates.get(STAGES.gnss))
    if reference is not None:
        references = {reference.name: reference, **references}
        if plan.reference in ("rtk_gnss", "gnss"):
            run.notes.append(f"reference: {plan.reference} (no ground truth in the recording; "
                             "the GNSS estimate is not scored against itself)")  # fmt: skip
            estimates.pop(STAGES.gnss, None)
    elif plan.reference == "none":
        base = next((name for name in filters if name in estimates), None)
        compared = f"compared with {base} (differences, not errors)" if base else "not scored"
        run.notes.append("no ground truth: the recording has no true pose, GNSS or reference "
                         f"file; the estimates are {compared}")  # fmt: skip
        if base is not None:
            references = {base: estimates[base], **references}
    return references, estimates


def _score(
    run: StageRunner, references: dict[str, Trajectory], estimates: dict[str, Trajectory]
) -> dict[str, dict[str, dict[str, EstimateEvaluation]]]:
    """``evaluations[reference][alignment][estimate]``; the LiDAR references vs the truth too."""
    config = run.config
    out: dict[str, dict[str, dict[str, EstimateEvaluation]]] = {}
    for ref_name, ref in references.items():
        candidates = dict(estimates)
        if not STAGES.is_lidar(ref_name):
            candidates |= {k: v for k, v in references.items() if STAGES.is_lidar(k)}
        for align in config.alignments:
            options = EvaluationOptions(
                align=align,
                t_max_diff=config.t_max_diff_s,
                re_lengths_m=tuple(config.re_lengths_m),
            )
            for name, est in candidates.items():
                if name == ref_name:
                    continue
                try:
                    result = evaluate(ref, est, options)
                except EvaluationError as exc:
                    run.notes.append(f"{name} vs {ref_name} ({align.value}): {exc}")
                    continue
                out.setdefault(ref_name, {}).setdefault(align.value, {})[name] = result
    return out


def result_of(
    name: str,
    evaluations: dict[str, dict[str, dict[str, EstimateEvaluation]]],
    alignments: list[AlignMethod],
    notes: list[str],
    gnss_degraded: GnssDegraded | None,
    plan: RecordingPlan,
    t_max_diff_s: float | None = None,
) -> ExperimentResult:
    """The typed result of ``evaluations[reference][alignment][estimate]`` (the first
    alignment is the primary one; ``t_max_diff_s`` the association window, seconds)."""
    estimates: dict[str, EstimateScores] = {}
    for ref_name, by_align in evaluations.items():
        for align, by_est in by_align.items():
            for est_name, evaluation in by_est.items():
                scores = estimates.setdefault(est_name, EstimateScores())
                scores.by_alignment.setdefault(align, {})[ref_name] = Score.of(evaluation)
    return ExperimentResult(name, alignments[0].value, estimates, list(notes), gnss_degraded,
                            reference=plan.reference, plan=plan.to_json(),
                            t_max_diff_s=t_max_diff_s)  # fmt: skip


def degraded_gnss_errors(
    bag: Path, plan: RecordingPlan, vs_truth: dict[str, dict[str, EstimateEvaluation]]
) -> GnssDegraded | None:
    """Max position error of each estimate (primary alignment vs the truth) while GNSS had no
    RTK fix; ``None`` when GNSS was fixed throughout or there is no truth or no GNSS."""
    topic = plan.topic("gnss")
    if topic is None or not vs_truth:
        return None
    stamps, quality = fix_qualities(bag, topic)
    if stamps.size < 2:
        return None
    period = float(np.median(np.diff(stamps)))
    intervals = degraded_intervals(stamps, quality != FixQuality.RTK_FIXED, period)
    if not intervals:
        return None
    by_est = next(iter(vs_truth.values()))
    max_error: dict[str, float] = {}
    for name, evaluation in by_est.items():
        worst = max_error_inside(evaluation, intervals)
        if worst is not None:
            max_error[name] = worst
    seconds = float(sum(end - start for start, end in intervals))
    return GnssDegraded(intervals, seconds, max_error)


@contextmanager
def _timed(run: StageRunner, name: str) -> Iterator[None]:
    run.on_stage(name, "running", 0.0)
    start = time.perf_counter()
    yield
    run.seconds[name] = time.perf_counter() - start
    run.on_stage(name, "done", run.seconds[name])


def run_experiment(
    request: ExperimentRequest,
    on_stage: StageCallback | None = None,
    on_plan: Callable[[RecordingPlan], None] | None = None,
) -> ExperimentOutcome:
    """Plan, run every stage (reusing cached ones), score every estimate, write the report.

    ``on_plan`` receives the plan once it is made, before any stage of the recording runs.

    Raises:
        VinenavError: a bad experiment, robot description, recording or parameter file;
            ambiguous roles; an ``out_dir`` that exists (without ``overwrite``), holds an input
            or cannot be written (checked first).
    """
    check_outputs(request.outputs(), request.input_paths(), overwrite=request.overwrite)
    config = request.config
    setup = resolve_setup(config)
    cache = StageCache(request.cache_dir or default_cache_dir())
    run = StageRunner(config, cache, on_stage)
    if config.bag is not None:
        if not config.bag.exists():
            raise InputError("no such recording", path=config.bag)
        bag = config.bag
        run.keys["recording"] = file_fingerprint(bag)
    else:
        bag = _simulate(run)
        run.keys["recording"] = run.keys["simulate"]
    plan, setup, given = plan_recording(config, setup, bag, list_topics(bag))
    if on_plan is not None:
        on_plan(plan)
    odometry = run_front_ends(run, bag, plan, setup, given)
    filters = run_filters(run, bag, plan, setup, odometry, given)
    lidar = run_lidar(run, bag, plan, setup, given)
    with _timed(run, "evaluate"):
        folders = {**odometry, **filters, **lidar}
        references, estimates = _trajectories(run, bag, plan, folders, list(filters))
        evaluations = _score(run, references, estimates)
        degraded = degraded_gnss_errors(bag, plan, evaluations.get(STAGES.truth, {}))
        result = result_of(config.name, evaluations, config.alignments, run.notes, degraded, plan,
                           config.t_max_diff_s)  # fmt: skip
    kind = report_kind("experiment")
    staged = staged_folder(request.out_dir, kind=kind, replace=request.overwrite)
    with _timed(run, "report"), staged as out_dir:
        for traj in (*references.values(), *estimates.values()):
            write_tum(traj, out_dir / f"{traj.name}.tum")
        write_json(out_dir / SUMMARY_FILE, result.to_json())
        page = (
            _write_report(run, out_dir, bag, plan, setup, references, estimates, evaluations)
            if request.write_report
            else None
        )
    report_path = None if page is None else request.out_dir / page.name
    return ExperimentOutcome(
        result,
        report_path,
        request.out_dir,
        dict(run.seconds),
        run.notes,
        plan,
        cache.pruned.summary(),
    )


def _write_report(
    run: StageRunner,
    out_dir: Path,
    bag: Path,
    plan: RecordingPlan,
    setup: Setup,
    references: dict[str, Trajectory],
    estimates: dict[str, Trajectory],
    evaluations: dict[str, dict[str, dict[str, EstimateEvaluation]]],
) -> Path:
    from vinenav.pipeline.experiment_report import report_data
    from vinenav.report.experiment_page import write_experiment_report

    data = report_data(
        run.config,
        bag,
        plan,
        list(setup.filters or {}),
        run.folders,
        references,
        estimates,
        evaluations,
        dict(run.seconds),
        list(run.notes),
    )
    return write_experiment_report(out_dir, data)
