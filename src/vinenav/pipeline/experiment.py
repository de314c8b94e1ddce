"""``vinenav experiment``: recording → odometries → filters → ground truth → scores → report.

Stages (each cached by content hash, see :mod:`.stage_cache`):

    simulate ─┬─ wheel ──┐
              ├─ gnss ───┼─ ekf_* (one per robot_localization YAML) ─┐
              ├─ vo ─────┘                                            ├─ evaluate ─ report
              └─ lidar_lsq, lidar_thesis (LiDAR ground truth) ────────┘

With a user's recording (``bag``) the ``simulate`` stage is replaced by the bag; a stage whose
input topics are missing is skipped and the report says so. Every estimate is scored against the
simulator's true pose (when the recording has ``/ground_truth/odom``) and against the LiDAR
reference, with every configured alignment (the first is the primary one).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np
import yaml

from vinenav.errors import EvaluationError, InputError, VinenavError
from vinenav.evaluation.alignment import AlignMethod
from vinenav.evaluation.evaluate import EstimateEvaluation, EvaluationOptions, evaluate
from vinenav.io.rosbag.poses import read_pose_topic
from vinenav.io.rosbag.read import list_topics
from vinenav.io.trajectories import read_tum, write_tum
from vinenav.output_files import (
    Output,
    check_outputs,
    report_kind,
    staged_folder,
    write_json,
    write_text,
)
from vinenav.pipeline.experiment_config import ExperimentConfig
from vinenav.pipeline.stage_cache import StageCache, default_cache_dir, file_fingerprint
from vinenav.pipeline.stage_files import FILTER_COUNTS, FILTERED, REFERENCE, VO_FRAMES
from vinenav.types import Trajectory

TRUTH_TOPIC = "/ground_truth/odom"
StageCallback = Callable[[str, str, float], None]
Outcome = TypeVar("Outcome", bound="Interruptible")


class Interruptible(Protocol):
    """An outcome that says whether the run was cut short by Ctrl-C or SIGTERM."""

    @property
    def interrupted(self) -> bool:
        """True when the outputs hold only what was computed before the interrupt."""


def completed(outcome: Outcome) -> Outcome:
    """``outcome``, unless its stage was interrupted: then the interrupt goes on, so that the
    stage cache keeps nothing (a shortened stage must never pass for the whole one)."""
    if outcome.interrupted:
        raise KeyboardInterrupt
    return outcome


"""``on_stage(stage, status, seconds)``; status is running, done, cached or skipped."""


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
        return [*self.inputs, config.bag, config.gnss_params, scenario, *config.filters.values()]


@dataclass
class ExperimentOutcome:
    """Everything measured, and where the report went."""

    summary: dict[str, Any]
    report_path: Path | None
    out_dir: Path
    stage_seconds: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


class _Run:
    """Shared state of one experiment run: cache, stage bookkeeping, outputs so far."""

    def __init__(self, request: ExperimentRequest, on_stage: StageCallback | None) -> None:
        self.request = request
        self.config = request.config
        self.cache = StageCache(request.cache_dir or default_cache_dir())
        self.on_stage = on_stage or (lambda _s, _st, _t: None)
        self.seconds: dict[str, float] = {}
        self.notes: list[str] = []
        self.keys: dict[str, str] = {}
        self.folders: dict[str, Path] = {}

    def stage(
        self, name: str, params: dict[str, Any], inputs: list[str], produce: Callable[[Path], None]
    ) -> Path:
        """Run (or fetch) one stage and record its timing."""
        self.on_stage(name, "running", 0.0)
        start = time.perf_counter()
        result = self.cache.run(name, params, [self.keys.get(i, i) for i in inputs], produce)
        elapsed = time.perf_counter() - start
        self.seconds[name] = elapsed
        self.keys[name] = result.key
        self.folders[name] = result.folder
        self.on_stage(name, "cached" if result.cached else "done", elapsed)
        return result.folder

    def skip(self, name: str, why: str) -> None:
        """Record that a stage could not run."""
        self.notes.append(f"{name} skipped: {why}")
        self.on_stage(name, "skipped", 0.0)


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


def _simulate(run: _Run) -> Path:
    from vinenav.pipeline.simulate import SimulateRequest, run_simulate
    from vinenav.sim.scenario_files import scenario_from_dict

    data = scenario_data(run.config)
    scenario_from_dict(data, "experiment scenario")  # validate before anything runs

    def produce(folder: Path) -> None:
        path = folder / "scenario.yaml"
        write_text(path, yaml.safe_dump(data, sort_keys=False))
        completed(run_simulate(SimulateRequest(out=folder / "run", scenario_path=path)))

    return run.stage("simulate", {"scenario": data}, [], produce) / "run"


def _front_ends(run: _Run, bag: Path, topics: dict[str, str]) -> dict[str, Path]:
    """Wheel, GNSS and visual odometry bags (those whose input topics exist)."""
    from vinenav.pipeline.frontends import (
        GnssRequest,
        WheelOdomRequest,
        run_gnss,
        run_wheel_odometry,
    )
    from vinenav.pipeline.vo import VoRequest, run_vo

    def produce_wheel(folder: Path) -> None:
        completed(
            run_wheel_odometry(
                WheelOdomRequest(bag=bag, out_bag=folder / "bag", tum_path=folder / "wheel.tum")
            )
        )

    gnss_params = run.config.gnss_params

    def produce_gnss(folder: Path) -> None:
        completed(
            run_gnss(
                GnssRequest(
                    source=bag,
                    params_path=gnss_params,
                    out_bag=folder / "bag",
                    tum_path=folder / "gnss.tum",
                )
            )
        )

    def produce_vo(folder: Path) -> None:
        outcome = completed(
            run_vo(VoRequest(input_path=bag, out_bag=folder / "bag", tum_path=folder / "vo.tum"))
        )
        frames = np.array(
            [[r.stamp_s, r.n_inliers, r.status.value == "lost"] for r in outcome.results],
            dtype=np.float64,
        ).reshape(-1, 3)
        np.savetxt(
            folder / VO_FRAMES, frames, delimiter=",", header="stamp_s,inliers,lost", comments=""
        )

    gnss_key = {"params": gnss_params.read_text(encoding="utf-8") if gnss_params else None}
    stages: tuple[tuple[str, str, Callable[[Path], None], dict[str, Any]], ...] = (
        ("wheel", "/wheel/joint_states", produce_wheel, {}),
        ("gnss", "/gps/fix", produce_gnss, gnss_key),
        ("vo", "/camera/color/image_raw", produce_vo, {}),
    )
    out: dict[str, Path] = {}
    for name, topic, produce, params in stages:
        if topic not in topics:
            run.skip(name, f"no {topic} in the recording")
            continue
        try:
            out[name] = run.stage(name, params, ["recording"], produce)
        except VinenavError as exc:  # e.g. a recording whose fixes are all unusable
            run.skip(name, str(exc))
    return out


def _filters(run: _Run, bag: Path, odometry: dict[str, Path]) -> dict[str, Path]:
    from vinenav.io.rl_params import read_rl_params

    available = set(list_topics(bag))
    for folder in odometry.values():
        available |= set(list_topics(folder / "bag"))
    bags = [bag, *(folder / "bag" for folder in odometry.values())]
    out: dict[str, Path] = {}
    for name, params_path in run.config.filters.items():
        params = read_rl_params(params_path)
        missing = sorted(s.topic for s in params.sensors if s.topic not in available)
        if missing:
            run.skip(name, f"its topics {missing} are in no input")
            continue
        out[name] = run.stage(
            name,
            {"params": params_path.read_text(encoding="utf-8")},
            ["recording", *odometry],
            _fuse_producer(bags, params_path),
        )
    return out


def _fuse_producer(bags: list[Path], params_path: Path) -> Callable[[Path], None]:
    from vinenav.pipeline.fuse import FuseRequest, run_fuse

    def produce(folder: Path) -> None:
        request = FuseRequest(bag_paths=bags, params_path=params_path, tum_path=folder / FILTERED)
        outcome = completed(run_fuse(request))
        write_json(
            folder / FILTER_COUNTS,
            {
                "counts": outcome.counts,
                "innovations": outcome.innovations,
                "warnings": outcome.warnings,
            },
        )

    return produce


def _lidar_producer(bag: Path, method: str) -> Callable[[Path], None]:
    from vinenav.pipeline.groundtruth import (
        GroundTruthMethod,
        GroundTruthRequest,
        run_groundtruth,
    )

    def produce(folder: Path) -> None:
        request = GroundTruthRequest(
            bag=bag, method=GroundTruthMethod(method), tum_path=folder / REFERENCE
        )
        run_groundtruth(request)

    return produce


def _ground_truth(run: _Run, bag: Path, topics: dict[str, str]) -> dict[str, Path]:
    out: dict[str, Path] = {}
    for method in run.config.groundtruth_methods:
        name = f"lidar_{method}"
        if "/scan" not in topics:
            run.skip(name, "no /scan in the recording")
            continue
        try:
            out[name] = run.stage(
                name, {"method": method}, ["recording"], _lidar_producer(bag, method)
            )
        except VinenavError as exc:
            run.skip(name, str(exc))
    return out


def _trajectories(
    run: _Run, bag: Path, topics: dict[str, str], folders: dict[str, Path]
) -> tuple[dict[str, Trajectory], dict[str, Trajectory]]:
    """References (truth, LiDAR) and estimates, read from the stage folders."""
    files = {"wheel": "wheel.tum", "gnss": "gnss.tum", "vo": "vo.tum"}
    references: dict[str, Trajectory] = {}
    estimates: dict[str, Trajectory] = {}
    if TRUTH_TOPIC in topics:
        references["truth"] = read_pose_topic(bag, TRUTH_TOPIC, name="truth")
    for name, folder in folders.items():
        default = REFERENCE if name.startswith("lidar_") else FILTERED
        path = folder / files.get(name, default)
        if not path.is_file():
            run.notes.append(f"{name} produced no trajectory")
            continue
        target = references if name.startswith("lidar_") else estimates
        target[name] = read_tum(path, name=name)
    return references, estimates


def _score(
    run: _Run, references: dict[str, Trajectory], estimates: dict[str, Trajectory]
) -> dict[str, dict[str, dict[str, EstimateEvaluation]]]:
    """``evaluations[reference][alignment][estimate]``; the LiDAR references vs the truth too."""
    config = run.config
    out: dict[str, dict[str, dict[str, EstimateEvaluation]]] = {}
    for ref_name, ref in references.items():
        candidates = dict(estimates)
        if ref_name == "truth":
            candidates |= {k: v for k, v in references.items() if k != "truth"}
        for align in config.alignments:
            options = EvaluationOptions(
                align=align,
                t_max_diff=config.t_max_diff_s,
                re_lengths_m=tuple(config.re_lengths_m),
            )
            for name, est in candidates.items():
                try:
                    result = evaluate(ref, est, options)
                except EvaluationError as exc:
                    run.notes.append(f"{name} vs {ref_name} ({align.value}): {exc}")
                    continue
                out.setdefault(ref_name, {}).setdefault(align.value, {})[name] = result
    return out


def _block(evaluation: EstimateEvaluation) -> dict[str, Any]:
    full = evaluation.summary()
    return {"ate": full["ate"], "re": full["re"], "re_pct": full["re_pct"], "n": full["n"]}


def summarise(
    evaluations: dict[str, dict[str, dict[str, EstimateEvaluation]]], alignments: list[AlignMethod]
) -> dict[str, Any]:
    """``summary.json``: per estimate ``vs_truth`` / ``vs_lidar`` (primary alignment) and
    ``by_alignment`` for the others."""
    primary = alignments[0].value
    ref_keys = {"truth": "vs_truth", "lidar_lsq": "vs_lidar", "lidar_thesis": "vs_lidar_thesis"}
    estimates: dict[str, Any] = {}
    for ref_name, by_align in evaluations.items():
        key = ref_keys.get(ref_name, f"vs_{ref_name}")
        for align, by_est in by_align.items():
            for name, evaluation in by_est.items():
                entry = estimates.setdefault(name, {})
                if align == primary:
                    entry[key] = _block(evaluation)
                else:
                    entry.setdefault("by_alignment", {}).setdefault(align, {})[key] = _block(
                        evaluation
                    )
    return {"primary_alignment": primary, "estimates": estimates}


def degraded_intervals(
    stamps_s: np.ndarray, quality: np.ndarray, period_s: float
) -> list[list[float]]:
    """Time intervals ``[start, end]`` (s) without an RTK fixed solution (quality != 4),
    including gaps longer than two fix periods where the receiver reported nothing."""
    intervals: list[list[float]] = []
    bad = quality != 4
    for k, stamp in enumerate(stamps_s):
        gap = k > 0 and stamp - stamps_s[k - 1] > 2.0 * period_s
        if gap:
            intervals.append([float(stamps_s[k - 1]), float(stamp)])
        if bad[k]:
            intervals.append([float(stamp), float(stamp) + period_s])
    merged: list[list[float]] = []
    for start, end in sorted(intervals):
        if merged and start <= merged[-1][1] + 1e-9:
            merged[-1][1] = max(merged[-1][1], end)
        else:
            merged.append([start, end])
    return merged


def degraded_gnss_errors(
    bag: Path, topics: dict[str, str], vs_truth: dict[str, dict[str, EstimateEvaluation]]
) -> dict[str, Any] | None:
    """Max position error of each estimate (primary alignment vs the truth) while GNSS had no
    RTK fix; ``None`` when GNSS was fixed throughout or there is no truth or no GNSS."""
    from vinenav.pipeline.experiment_report import gnss_quality

    series = gnss_quality(bag, set(topics))
    if series is None or series.stamps_s.size < 2 or not vs_truth:
        return None
    period = float(np.median(np.diff(series.stamps_s)))
    intervals = degraded_intervals(series.stamps_s, series.values, period)
    if not intervals:
        return None
    by_est = next(iter(vs_truth.values()))
    max_error: dict[str, float] = {}
    for name, evaluation in by_est.items():
        stamps = evaluation.ate.stamps_s
        if stamps is None:
            continue
        inside = np.zeros(stamps.size, dtype=bool)
        for start, end in intervals:
            inside |= (stamps >= start) & (stamps <= end)
        if inside.any():
            max_error[name] = float(evaluation.ate.trans_m[inside].max())
    return {
        "intervals_s": intervals,
        "seconds": float(sum(end - start for start, end in intervals)),
        "max_error_m": max_error,
    }


@contextmanager
def _timed(run: _Run, name: str) -> Iterator[None]:
    run.on_stage(name, "running", 0.0)
    start = time.perf_counter()
    yield
    run.seconds[name] = time.perf_counter() - start
    run.on_stage(name, "done", run.seconds[name])


def run_experiment(
    request: ExperimentRequest, on_stage: StageCallback | None = None
) -> ExperimentOutcome:
    """Run every stage (reusing cached ones), score every estimate, write the report.

    Raises:
        VinenavError: a bad experiment, recording or parameter file; an ``out_dir`` that exists
            (without ``overwrite``), holds an input or cannot be written (checked first).
    """
    check_outputs(request.outputs(), request.input_paths(), overwrite=request.overwrite)
    run = _Run(request, on_stage)
    config = run.config
    if config.bag is not None:
        if not config.bag.exists():
            raise InputError("no such recording", path=config.bag)
        bag = config.bag
        run.keys["recording"] = file_fingerprint(bag)
    else:
        bag = _simulate(run)
        run.keys["recording"] = run.keys["simulate"]
    topics = list_topics(bag)
    usable = {"/wheel/joint_states", "/gps/fix", "/camera/color/image_raw", "/scan", "/imu/data"}
    if not usable & set(topics):
        raise InputError(
            f"no usable topic (expected some of {sorted(usable)}); it has {sorted(topics)}",
            path=bag,
        )
    odometry = _front_ends(run, bag, topics)
    filters = _filters(run, bag, odometry)
    lidar = _ground_truth(run, bag, topics)
    with _timed(run, "evaluate"):
        references, estimates = _trajectories(run, bag, topics, {**odometry, **filters, **lidar})
        evaluations = _score(run, references, estimates)
        summary = summarise(evaluations, config.alignments)
        degraded = degraded_gnss_errors(bag, topics, evaluations.get("truth", {}))
        if degraded is not None:
            summary["gnss_degraded"] = degraded
        summary["experiment"] = config.name
        summary["notes"] = run.notes
    kind = report_kind("experiment")
    staged = staged_folder(request.out_dir, kind=kind, replace=request.overwrite)
    with _timed(run, "report"), staged as out_dir:
        for traj in (*references.values(), *estimates.values()):
            write_tum(traj, out_dir / f"{traj.name}.tum")
        write_json(out_dir / "summary.json", summary)
        page = (
            _write_report(run, out_dir, bag, references, estimates, evaluations, summary)
            if request.write_report
            else None
        )
    report_path = None if page is None else request.out_dir / page.name
    return ExperimentOutcome(summary, report_path, request.out_dir, dict(run.seconds), run.notes)


def _write_report(
    run: _Run,
    out_dir: Path,
    bag: Path,
    references: dict[str, Trajectory],
    estimates: dict[str, Trajectory],
    evaluations: dict[str, dict[str, dict[str, EstimateEvaluation]]],
    summary: dict[str, Any],
) -> Path:
    from vinenav.pipeline.experiment_report import report_data
    from vinenav.report.experiment_page import write_experiment_report

    data = report_data(
        run.config,
        bag,
        run.folders,
        references,
        estimates,
        evaluations,
        summary,
        dict(run.seconds),
        list(run.notes),
    )
    return write_experiment_report(out_dir, data)
