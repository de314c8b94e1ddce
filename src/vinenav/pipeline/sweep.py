"""``vinenav sweep``: one experiment over many seeds (and settings) on a Dask cluster.

Each run is a full experiment written to ``OUT/seed_<n>/`` (numbers only: ``summary.json`` and
the trajectories); the stage cache is shared, so a sweep that is run again only recomputes what
changed. The aggregate holds, per estimate and reference, the mean ATE RMSE over the seeds with
a 95 % Student-t confidence interval. Every seed runs with the inputs as they were when the sweep
started: a file the experiment reads (a filter's parameters, the robot description...) that is
edited meanwhile stops the sweep with an error naming it, rather than mixing two versions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats as scipy_stats

from vinenav.errors import InputError
from vinenav.evaluation.result import ExperimentResult
from vinenav.output_files import Output, check_outputs, report_kind, staged_folder, write_json
from vinenav.pipeline.cluster import dask_client
from vinenav.pipeline.experiment import ExperimentRequest, run_experiment
from vinenav.pipeline.experiment_config import ExperimentConfig, experiment_from_dict
from vinenav.pipeline.stage_cache import default_cache_dir, file_fingerprint


@dataclass(frozen=True)
class SweepRequest:
    """The experiment, the seeds, the cluster and the output folder.

    Attributes:
        config: the experiment (its seed is replaced by each of ``seeds``).
        seeds: simulation seeds, one run each.
        out_dir: ``OUT/seed_<n>/`` per run, ``OUT/sweep.json`` and ``OUT/index.html``.
        scheduler: a Dask scheduler address (``tcp://host:8786``); ``None`` starts a local
            cluster of ``workers`` processes on this machine.
        workers: processes of the local cluster.
        overwrite: replace an existing ``out_dir`` written by an earlier sweep.
        cache_dir: the shared stage cache.
        inputs: files the user gave (the experiment YAML); never written over.
    """

    config: ExperimentConfig
    seeds: Sequence[int]
    out_dir: Path
    scheduler: str | None = None
    workers: int = 2
    overwrite: bool = False
    cache_dir: Path | None = None
    inputs: tuple[Path, ...] = ()


@dataclass(frozen=True)
class SweepOutcome:
    """Per-seed results, the aggregate, and where the page is."""

    runs: dict[int, ExperimentResult]
    aggregate: dict[str, Any]
    report_path: Path


def input_fingerprints(config: ExperimentConfig) -> dict[str, str]:
    """``{path: fingerprint}`` of every existing file the experiment reads."""
    request = ExperimentRequest(config=config, out_dir=Path())
    paths = {Path(p) for p in request.input_paths() if p is not None and Path(p).exists()}
    return {str(p): file_fingerprint(p) for p in sorted(paths)}


def check_unchanged(fingerprints: dict[str, str]) -> None:
    """Raise if a file changed (or went) since its fingerprint was taken.

    Raises:
        InputError: naming the first such file.
    """
    for path, fingerprint in fingerprints.items():
        now = file_fingerprint(Path(path)) if Path(path).exists() else None
        if now != fingerprint:
            raise InputError(
                "changed after the sweep started; every seed must run with the same inputs: "
                "run the sweep again",
                path=path,
            )


def run_one(
    config_data: dict[str, Any],
    seed: int,
    out_dir: str,
    cache_dir: str,
    fingerprints: dict[str, str],
) -> dict[str, Any]:
    """One seed of the sweep (runs on a worker; plain data in and out), with the experiment's
    inputs checked against ``fingerprints`` before and after it."""
    check_unchanged(fingerprints)
    config = experiment_from_dict({**config_data, "seed": seed})
    request = ExperimentRequest(
        config=config,
        out_dir=Path(out_dir),
        cache_dir=Path(cache_dir),
        write_report=False,
    )
    result = run_experiment(request).result.to_json()
    check_unchanged(fingerprints)
    return result


def confidence_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and the two ends of its Student-t confidence interval (one value: a point)."""
    mean = float(np.mean(values))
    if values.size < 2:
        return mean, mean, mean
    half = float(
        scipy_stats.t.ppf(0.5 + level / 2.0, values.size - 1)
        * np.std(values, ddof=1)
        / math.sqrt(values.size)
    )
    return mean, mean - half, mean + half


def aggregate(runs: dict[int, ExperimentResult]) -> dict[str, Any]:
    """``{estimate: {vs_key: {mean, ci95_low, ci95_high, std, min, max, n_runs}}}`` of ATE RMSE
    (primary alignment)."""
    values: dict[str, dict[str, list[float]]] = {}
    for result in runs.values():
        for name in result.estimates:
            for reference in result.references():
                rmse = result.ate_rmse(name, reference)
                if rmse is not None:
                    key = result.key_of(reference)
                    values.setdefault(name, {}).setdefault(key, []).append(rmse)
    out: dict[str, Any] = {}
    for name, by_key in values.items():
        for key, series in by_key.items():
            arr = np.asarray(series)
            mean, low, high = confidence_interval(arr)
            out.setdefault(name, {})[key] = {
                "mean": mean,
                "ci95_low": low,
                "ci95_high": high,
                "std": float(np.std(arr, ddof=1)) if arr.size > 1 else 0.0,
                "min": float(arr.min()),
                "max": float(arr.max()),
                "n_runs": int(arr.size),
            }
    return out


def run_sweep(
    request: SweepRequest, on_done: Callable[[int, int], None] | None = None
) -> SweepOutcome:
    """Run every seed on the cluster, then write ``sweep.json`` and the aggregate page.

    ``on_done(finished, total)`` is called as runs complete. The folder is built beside
    ``out_dir`` and moved into place when every run is done.

    Raises:
        InputError: no seeds, an ``out_dir`` that exists (without ``overwrite``) or cannot be
            written, a scheduler that cannot be reached; a run's own error names the seed.
    """
    if not request.seeds:
        raise InputError("no seeds to run", field="--seeds")
    config = request.config
    scenario = config.scenario.path if config.scenario is not None else None
    check_outputs(
        [Output("--out", request.out_dir, kind=report_kind("sweep"))],
        [*request.inputs, config.gnss_params, scenario, *config.filters.values()],
        overwrite=request.overwrite,
    )
    from vinenav.report.sweep_page import write_sweep_report

    staged = staged_folder(request.out_dir, kind=report_kind("sweep"), replace=request.overwrite)
    with staged as work:
        runs = _run_seeds(request, work, on_done)
        summary: dict[str, Any] = {
            "experiment": request.config.name,
            "seeds": list(runs),
            "aggregate": aggregate(runs),
            "runs": {str(seed): result.to_json()["estimates"] for seed, result in runs.items()},
        }
        write_json(work / "sweep.json", summary)
        page = write_sweep_report(work, request.config.name, runs, summary["aggregate"])
    return SweepOutcome(runs, summary["aggregate"], request.out_dir / page.name)


def _run_seeds(
    request: SweepRequest, work: Path, on_done: Callable[[int, int], None] | None
) -> dict[int, ExperimentResult]:
    """Every seed's experiment result, run on the cluster into ``work/seed_<n>``."""
    from dask.distributed import as_completed

    cache = str(request.cache_dir or default_cache_dir())
    data = request.config.model_dump(mode="json")
    fingerprints = input_fingerprints(request.config)
    runs: dict[int, ExperimentResult] = {}
    with dask_client(request.scheduler, request.workers) as client:
        futures = {
            client.submit(
                run_one, data, seed, str(work / f"seed_{seed}"), cache, fingerprints, pure=False
            ): seed
            for seed in request.seeds
        }
        completed = as_completed(futures)  # type: ignore[no-untyped-call]
        for done, future in enumerate(completed, start=1):
            seed = futures[future]
            try:
                runs[seed] = ExperimentResult.from_json(future.result(), f"seed {seed}")
            except InputError as exc:
                raise InputError(f"seed {seed}: {exc}") from None
            if on_done is not None:
                on_done(done, len(futures))
    return dict(sorted(runs.items()))
