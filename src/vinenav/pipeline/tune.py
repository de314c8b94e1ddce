"""``vinenav tune``: a filter's noise parameters from a recording alone, by innovation likelihood.

What is tuned: the process noise ``Q`` by blocks of its diagonal (position, orientation, linear
velocity, angular velocity, linear acceleration: each block's rows and columns scaled by one
factor, so the ratios inside a block and any correlations are kept) and, per measurement part
of each sensor (``odom0_twist``, ``imu0_pose``…), a factor on the covariance the messages
report (``<sensor>_covariance_scale`` in the YAML). The filter itself is not changed.

How: maximum likelihood on the innovations (the prediction-error decomposition of Mehra 1970,
"On the identification of variances and adaptive Kalman filtering", IEEE TAC 15(2)): every
candidate set of factors is a full filter run over the recording, scored by
``log L = -½ Σ (log det S + νᵀ S⁻¹ ν + m log 2π)`` (:mod:`vinenav.fusion.consistency`). No ground
truth is needed: a too small noise makes NIS values large, a too large one makes ``log det S``
large. The search is a compass (pattern) search on the logarithms of the factors: each round
tries every factor times and divided by its step, all those runs in parallel on Dask; the best
improving move per factor are combined (kept if the combination beats the best single move);
the step of a factor that moved doubles (up to x100), that of one that did not is halved; the
search starts at x4 and ends when every step is below x1.05. The result is
checked as Bar-Shalom et al. (2001, §5.4) check filters: the NIS of each sensor against its
χ² distribution (mean and share inside the 95 % band), before and after.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.errors import InputError
from vinenav.evaluation.alignment import AlignMethod
from vinenav.evaluation.evaluate import EvaluationOptions, evaluate
from vinenav.evaluation.stats import Statistics
from vinenav.filter_params import STATE_SIZE, FilterParams
from vinenav.fusion.consistency import InnovationLog
from vinenav.fusion.localizer import FilteredState, Localizer, make_filter
from vinenav.fusion.model import Array
from vinenav.io.rl_params import read_rl_params, tuned_params_text
from vinenav.io.rosbag.poses import read_pose_topic
from vinenav.io.rosbag.read import list_topics, read_sensor_messages, read_static_transforms
from vinenav.output_files import Output, check_outputs, json_text, write_text
from vinenav.pipeline.cluster import dask_client
from vinenav.recording import SIM_TOPICS
from vinenav.types import StaticTransform, Trajectory

PROCESS_BLOCKS: dict[str, tuple[int, ...]] = {
    "position": (0, 1, 2),
    "orientation": (3, 4, 5),
    "linear_velocity": (6, 7, 8),
    "angular_velocity": (9, 10, 11),
    "linear_acceleration": (12, 13, 14),
}
_PART_SLOT = {"pose": 0, "twist": 1, "accel": 2}
INITIAL_STEP = math.log(4.0)
MIN_STEP = math.log(1.05)
MAX_STEP = math.log(100.0)
LOG_LIMIT = math.log(1e6)  # no factor beyond 1e±6 of the given value


@dataclass(frozen=True)
class Recording:
    """The sensor messages of the filter (topic, sample, arrival s), static transforms, truth."""

    messages: list[tuple[str, Any, float]]
    transforms: list[StaticTransform]
    truth: Trajectory | None = None


@dataclass(frozen=True)
class Score:
    """One filter run: its innovation log-likelihood and NIS consistency (and trajectory)."""

    log_likelihood: float
    sensors: dict[str, dict[str, float]]
    parts: dict[str, dict[str, float]]
    trajectory: Trajectory | None = None


@dataclass(frozen=True)
class TuneRequest:
    """What to tune, on what, and where to write.

    Attributes:
        bag_paths: the recording (ROS 1 or 2 bags read together, as ``vinenav fuse``).
        params_path: robot_localization YAML to start from; ``node`` picks its node.
        out_params: the tuned YAML to write (the output rule of :mod:`vinenav.output_files`).
        report_path: the JSON report to write (same rule).
        scheduler: a Dask scheduler address; ``None`` starts a local cluster of ``workers``
            processes (0: evaluate in this process, no Dask).
        max_rounds: rounds of the compass search at most.
        process_noise, measurement_noise: which of the two to tune.
        truth_topic: poses to score ATE (posyaw) before and after, when the recording has them.
    """

    bag_paths: Sequence[Path]
    params_path: Path
    out_params: Path
    report_path: Path
    node: str | None = None
    scheduler: str | None = None
    workers: int = 2
    max_rounds: int = 12
    process_noise: bool = True
    measurement_noise: bool = True
    overwrite: bool = False
    truth_topic: str = SIM_TOPICS.ground_truth


@dataclass(frozen=True)
class TuneOutcome:
    """The tuned factors, the scores before and after, the trace and the report's content."""

    names: list[str]
    log_factors: Array
    before: Score
    after: Score
    trace: list[dict[str, Any]]
    report: dict[str, Any] = field(default_factory=dict)


def load_recording(bag_paths: Sequence[Path], config: FilterParams, truth_topic: str) -> Recording:
    """Read the filter's topics (record order), ``/tf_static`` and, if present, the truth."""
    topics = [s.topic for s in config.sensors]
    messages = [(m.topic, m.sample, m.receive_s) for m in read_sensor_messages(bag_paths, topics)]
    if not messages:
        raise InputError("none of the filter's topics has a message", field="--params")
    truth = None
    for path in bag_paths:
        if truth_topic in list_topics(path):
            truth = read_pose_topic(path, truth_topic, name="truth")
            break
    return Recording(messages, read_static_transforms(bag_paths), truth)


def score(recording: Recording, config: FilterParams, keep_trajectory: bool = False) -> Score:
    """Run the filter over the recording; the innovation log-likelihood and NIS per sensor."""
    log = InnovationLog()
    stamps: list[float] = []
    positions: list[Array] = []
    quats: list[Array] = []

    def keep(out: FilteredState) -> None:
        if keep_trajectory and np.all(np.isfinite(out.state)):
            stamps.append(out.stamp_s)
            positions.append(out.position_xyz)
            quats.append(out.quat_xyzw)

    localizer = Localizer(config, recording.transforms, on_output=keep, on_innovation=log)
    for topic, sample, receive_s in recording.messages:
        localizer.feed_topic(topic, sample, receive_s)
    localizer.finish()
    trajectory = None
    if stamps:
        trajectory = Trajectory(
            np.array(stamps), np.array(positions), np.array(quats), name="filtered"
        )
    return Score(log.log_likelihood(), log.by_sensor(), log.by_label(), trajectory)


def parameter_names(
    config: FilterParams, labels: Sequence[str], process_noise: bool, measurement_noise: bool
) -> list[str]:
    """``Q:<block>`` for each process-noise block, ``R:<label>`` for each measured part."""
    names: list[str] = []
    if process_noise:
        names += [f"Q:{block}" for block in PROCESS_BLOCKS]
    if measurement_noise:
        sensors = {s.name for s in config.sensors}
        for label in sorted(labels):
            sensor, _, part = label.rpartition("_")
            if sensor in sensors and part in _PART_SLOT:
                names.append(f"R:{label}")
    return names


def configured(base: FilterParams, names: Sequence[str], log_factors: Array) -> FilterParams:
    """``base`` with every named factor ``exp(log_factor)`` applied (``Q`` as ``D Q D``)."""
    Q = process_noise(base)
    d = np.ones(STATE_SIZE)
    scales = {s.name: list(s.covariance_scale) for s in base.sensors}
    for name, value in zip(names, log_factors.tolist(), strict=True):
        kind, _, what = name.partition(":")
        if kind == "Q":
            d[list(PROCESS_BLOCKS[what])] = math.exp(0.5 * value)
        else:
            sensor, _, part = what.rpartition("_")
            scales[sensor][_PART_SLOT[part]] *= math.exp(value)
    sensors = tuple(
        replace(s, covariance_scale=(scales[s.name][0], scales[s.name][1], scales[s.name][2]))
        for s in base.sensors
    )
    return replace(base, process_noise_covariance=d[:, None] * Q * d[None, :], sensors=sensors)


def process_noise(config: FilterParams) -> Array:
    """The (15, 15) ``Q`` per second the filter of ``config`` uses (robot_localization's default
    when the YAML gives none)."""
    return make_filter(config).process_noise


def tune_recording(
    recording: Recording,
    base: FilterParams,
    evaluator: Callable[[Sequence[FilterParams]], list[Score]],
    max_rounds: int,
    process_noise: bool = True,
    measurement_noise: bool = True,
) -> tuple[list[str], Array, Score, list[dict[str, Any]]]:
    """The factor names, their tuned logarithms, the score of ``base`` and the search trace.

    Raises:
        InputError: nothing to tune.
    """
    before = score(recording, base, keep_trajectory=True)
    names = parameter_names(base, list(before.parts), process_noise, measurement_noise)
    if not names:
        raise InputError("nothing to tune: no process noise and no measured part selected")

    def evaluate_many(points: list[Array]) -> list[float]:
        return [s.log_likelihood for s in evaluator([configured(base, names, p) for p in points])]

    theta, trace = compass_search(evaluate_many, len(names), max_rounds, before.log_likelihood)
    return names, theta, before, trace


class _Evaluator:
    """Scores configurations in this process, or on Dask with ``client`` (the recording sent
    to every worker once)."""

    def __init__(self, recording: Recording, client: Any = None) -> None:
        self.recording = recording
        self.client = client
        self.evaluations = 0
        if client is not None:
            self._remote = client.scatter(recording, broadcast=True)

    def __call__(self, configs: Sequence[FilterParams]) -> list[Score]:
        self.evaluations += len(configs)
        if self.client is None:
            return [score(self.recording, c) for c in configs]
        futures = [self.client.submit(score, self._remote, c, pure=False) for c in configs]
        return list(self.client.gather(futures))


def compass_search(
    evaluate_many: Callable[[list[Array]], list[float]],
    size: int,
    max_rounds: int,
    start_value: float,
) -> tuple[Array, list[dict[str, Any]]]:
    """Maximise ``f(θ)`` over ``θ`` (``size``,) from 0 by the compass search described above.

    ``evaluate_many`` scores a batch of points (evaluated in parallel); ``start_value`` is
    ``f(0)``. Returns the best point and the trace: per round the best value, the number of
    points tried and which coordinates moved.
    """
    theta = np.zeros(size)
    best = start_value
    step = np.full(size, INITIAL_STEP)
    trace: list[dict[str, Any]] = [{"round": 0, "log_likelihood": best, "tried": 1, "moved": []}]
    for round_no in range(1, max_rounds + 1):
        if size == 0 or float(step.max()) < MIN_STEP:
            break
        active = [i for i in range(size) if step[i] >= MIN_STEP]
        points: list[Array] = []
        for i in active:
            for sign in (1.0, -1.0):
                p = theta.copy()
                p[i] = float(np.clip(p[i] + sign * step[i], -LOG_LIMIT, LOG_LIMIT))
                points.append(p)
        values = evaluate_many(points)
        tried = len(points)
        combined = theta.copy()
        moved: list[int] = []
        best_single, best_single_value = theta, best
        for k, i in enumerate(active):
            pair = values[2 * k : 2 * k + 2]
            j = int(np.argmax(pair))
            if pair[j] > best:
                combined[i] = points[2 * k + j][i]
                moved.append(i)
                if pair[j] > best_single_value:
                    best_single, best_single_value = points[2 * k + j], pair[j]
        if len(moved) > 1:
            combined_value = evaluate_many([combined])[0]
            tried += 1
            if combined_value >= best_single_value:
                best_single, best_single_value = combined, combined_value
            else:
                moved = [int(np.flatnonzero(best_single != theta)[0])]
        for i in active:
            step[i] = min(2.0 * step[i], MAX_STEP) if i in moved else 0.5 * step[i]
        theta, best = best_single.copy(), best_single_value
        trace.append({"round": round_no, "log_likelihood": best, "tried": tried, "moved": moved})
    return theta, trace


def _ate_rmse(truth: Trajectory | None, estimate: Trajectory | None) -> float | None:
    if truth is None or estimate is None:
        return None
    result = evaluate(truth, estimate, EvaluationOptions(align=AlignMethod.POSYAW, re_lengths_m=()))
    return Statistics.of(result.ate.trans_m).rmse


def run_tune(
    request: TuneRequest, on_round: Callable[[dict[str, Any]], None] | None = None
) -> TuneOutcome:
    """Tune, then write the tuned YAML and the JSON report.

    ``on_round`` is called with each round's trace entry.

    Raises:
        InputError: bad parameters or bags, an existing output without ``overwrite``, an
            unreachable scheduler, nothing to tune.
    """
    check_outputs(
        [Output("--out", request.out_params), Output("--report", request.report_path)],
        [*request.bag_paths, request.params_path],
        overwrite=request.overwrite,
    )
    base = read_rl_params(request.params_path, request.node)
    if not base.sensors:
        raise InputError("no sensor inputs configured", path=request.params_path)
    recording = load_recording(request.bag_paths, base, request.truth_topic)
    with contextlib.ExitStack() as stack:
        local_only = request.scheduler is None and request.workers == 0
        client = None if local_only else stack.enter_context(
            dask_client(request.scheduler, request.workers)
        )  # fmt: skip
        evaluator = _Evaluator(recording, client)
        names, theta, before, trace = tune_recording(
            recording, base, evaluator, request.max_rounds, request.process_noise,
            request.measurement_noise,
        )  # fmt: skip
    if on_round is not None:
        for entry in trace:
            on_round(entry)
    tuned = configured(base, names, theta)
    after = score(recording, tuned, keep_trajectory=True)
    report = _report(request, base, tuned, names, theta, before, after, trace, recording)
    report["evaluations"] = evaluator.evaluations + 2
    comment = (
        f"Tuned by `vinenav tune` from {Path(request.params_path).name} on "
        f"{', '.join(Path(p).name for p in request.bag_paths)}:\n"
        f"innovation log-likelihood {before.log_likelihood:.1f} -> {after.log_likelihood:.1f} "
        f"over {report['evaluations']} filter runs; report {request.report_path.name}.\n"
        "<sensor>_covariance_scale is vinenav's (pose, twist, acceleration) factor on the\n"
        "covariances the messages report; robot_localization ignores it."
    )
    scales = {s.name: s.covariance_scale for s in tuned.sensors}
    text = tuned_params_text(
        request.params_path, request.node, process_noise(tuned), scales, comment
    )
    report_text = json_text(report)
    write_text(request.out_params, text, replace=request.overwrite)
    write_text(request.report_path, report_text, replace=request.overwrite)
    return TuneOutcome(names, theta, before, after, trace, report)


def _report(
    request: TuneRequest,
    base: FilterParams,
    tuned: FilterParams,
    names: list[str],
    theta: Array,
    before: Score,
    after: Score,
    trace: list[dict[str, Any]],
    recording: Recording,
) -> dict[str, Any]:
    def block(s: Score) -> dict[str, Any]:
        out: dict[str, Any] = {
            "log_likelihood": s.log_likelihood,
            "sensors": s.sensors,
            "parts": s.parts,
        }
        ate = _ate_rmse(recording.truth, s.trajectory)
        if ate is not None:
            out["ate_rmse_m"] = ate
        return out

    return {
        "recording": [str(p) for p in request.bag_paths],
        "params": str(request.params_path),
        "node": base.node,
        "method": "maximum innovation likelihood (Mehra 1970), compass search on log factors",
        "factors": {n: math.exp(v) for n, v in zip(names, theta.tolist(), strict=True)},
        "likelihood_trace": [{**e, "moved": [names[i] for i in e["moved"]]} for e in trace],
        "before": block(before),
        "after": block(after),
        "changes": {
            "process_noise_diagonal": {
                "before": np.diagonal(process_noise(base)).tolist(),
                "after": np.diagonal(process_noise(tuned)).tolist(),
            },
            "covariance_scale": {
                s.name: {"before": list(b.covariance_scale), "after": list(s.covariance_scale)}
                for b, s in zip(base.sensors, tuned.sensors, strict=True)
            },
        },
    }
