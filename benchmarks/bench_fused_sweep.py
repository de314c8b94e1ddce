"""Is the fused filter at least as good as its best input (issue #17)? Sweeps of the shipped
experiments (camera on) and, per experiment, the ATE RMSE (primary alignment, against the
simulator's truth) of ``gnss``, ``ekf_gps``, ``ekf_vo`` and ``ekf_fused``: the mean over the
seeds and the worst seed; ``ekf_fused`` over the better of ``ekf_gps`` and ``ekf_vo``, per seed;
and where GNSS had no RTK fix (the gnss_outage experiment) each filter's max error inside those
intervals (``summary.json``: ``gnss_degraded``).

The goals: fused / best <= 1.1 on every seed of every experiment, and inside the outage the fused
filter's max error <= ``ekf_vo``'s on every seed. The default seeds, 4..11, are the ones the
fused preset was not tuned on (``configs/fused.yaml`` says what each constant saw).

``--fused FILE`` replaces the shipped fused preset (the other filters stay the robot's), to
score a candidate; ``--from DIR`` reads the sweep folders an earlier run kept with ``--out DIR``
instead of running. Stage outputs come from the shared cache, so a second run only recomputes
what changed. The last line printed is ``fused_over_best_worst X ratio`` (the worst seed of all
experiments; the goal is <= 1.1).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from vinenav.commands.experiment import parse_seeds
from vinenav.evaluation.result import ExperimentResult
from vinenav.pipeline.experiment_config import (
    CONFIGS_DIR,
    ExperimentConfig,
    apply_settings,
    load_experiment,
)
from vinenav.pipeline.robot_config import load_robot
from vinenav.pipeline.sweep import SweepRequest, run_sweep

EXPERIMENTS = ("thesis_replica", "row_uturn", "gnss_outage")
ESTIMATES = ("gnss", "ekf_gps", "ekf_vo", "ekf_fused")
SINGLE = ("ekf_gps", "ekf_vo")
RATIO_GOAL = 1.1


def _config(name: str, fused: Path | None) -> ExperimentConfig:
    """The shipped experiment, with ``fused`` in place of its ``ekf_fused`` preset."""
    config = load_experiment(CONFIGS_DIR / "experiments" / f"{name}.yaml")
    if fused is None or config.robot is None:
        return config
    filters = {k: str(v) for k, v in load_robot(config.robot).filters.items()}
    filters["ekf_fused"] = str(fused.resolve())
    return apply_settings(config, {"filters": filters})


def sweep_runs(name: str, seeds: list[int], workers: int, out: Path,
               fused: Path | None) -> tuple[dict[int, ExperimentResult], float]:  # fmt: skip
    """Every seed's result of one experiment and the sweep's wall seconds."""
    start = time.perf_counter()
    request = SweepRequest(_config(name, fused), seeds, out / name, workers=workers,
                           overwrite=True)  # fmt: skip
    outcome = run_sweep(request)
    return outcome.runs, time.perf_counter() - start


def read_runs(folder: Path, seeds: list[int]) -> dict[int, ExperimentResult]:
    """The results an earlier sweep wrote (``DIR/seed_<n>/summary.json``)."""
    runs = {}
    for seed in seeds:
        path = folder / f"seed_{seed}" / "summary.json"
        runs[seed] = ExperimentResult.from_json(json.loads(path.read_text()), str(path))
    return runs


def table(name: str, runs: dict[int, ExperimentResult]) -> tuple[float, bool | None]:
    """Print one experiment's tables; return its worst fused/best ratio and whether the fused
    filter's in-outage max error was <= ekf_vo's on every seed (``None``: no outage)."""
    ate = {e: np.array([r.ate_rmse(e, "truth") or np.nan for r in runs.values()])
           for e in ESTIMATES}  # fmt: skip
    best = np.minimum(ate["ekf_gps"], ate["ekf_vo"])
    ratio = ate["ekf_fused"] / best
    seeds = list(runs)
    print(f"\n## {name}: seeds {seeds[0]}..{seeds[-1]} ({len(seeds)}), ATE RMSE m vs the truth "
          f"({next(iter(runs.values())).primary_alignment})")  # fmt: skip
    print("| estimate | mean | worst seed |")
    print("|---|---|---|")
    for e in ESTIMATES:
        worst = int(np.nanargmax(ate[e]))
        print(f"| {e} | {np.nanmean(ate[e]):.4f} | {ate[e][worst]:.4f} (seed {seeds[worst]}) |")
    worst = int(np.nanargmax(ratio))
    print(f"| fused / best of ekf_gps, ekf_vo | {np.nanmean(ratio):.3f} | {ratio[worst]:.3f} "
          f"(seed {seeds[worst]}) |")  # fmt: skip
    print("per seed (seed: gps vo fused ratio): " + "; ".join(
        f"{s}: {ate['ekf_gps'][k]:.4f} {ate['ekf_vo'][k]:.4f} {ate['ekf_fused'][k]:.4f} "
        f"{ratio[k]:.2f}" for k, s in enumerate(seeds)))  # fmt: skip
    print(f"seeds with fused <= {RATIO_GOAL} x best: {int(np.sum(ratio <= RATIO_GOAL))}/"
          f"{len(seeds)}")  # fmt: skip
    outage_ok: bool | None = None
    degraded = [r.gnss_degraded for r in runs.values()]
    if all(d is not None for d in degraded):
        inside = {e: np.array([d.max_error_m.get(e, np.nan) for d in degraded if d is not None])
                  for e in ("ekf_gps", "ekf_vo", "ekf_fused")}  # fmt: skip
        seconds = [d.seconds for d in degraded if d is not None]
        print(f"max error inside the GNSS outage ({min(seconds):.0f}-{max(seconds):.0f} s without "
              "an RTK fix), m:")  # fmt: skip
        print("| estimate | mean | worst seed |")
        print("|---|---|---|")
        for e, values in inside.items():
            k = int(np.nanargmax(values))
            print(f"| {e} | {np.nanmean(values):.4f} | {values[k]:.4f} (seed {seeds[k]}) |")
        over = inside["ekf_fused"] / inside["ekf_vo"]
        print("per seed (seed: vo fused fused/vo): " + "; ".join(
            f"{s}: {inside['ekf_vo'][k]:.4f} {inside['ekf_fused'][k]:.4f} {over[k]:.2f}"
            for k, s in enumerate(seeds)))  # fmt: skip
        met = int(np.sum(inside["ekf_fused"] <= inside["ekf_vo"]))
        print(f"seeds with fused <= ekf_vo inside the outage: {met}/{len(seeds)}")
        print(f"outage_fused_over_vo_worst {np.nanmax(over):.3f} ratio")
        outage_ok = met == len(seeds)
    return float(np.nanmax(ratio)), outage_ok


def main() -> None:
    """Run (or read) the sweeps and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiments", nargs="+", default=list(EXPERIMENTS), choices=EXPERIMENTS)
    parser.add_argument("--seeds", default="4..11", type=parse_seeds)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--fused", type=Path, help="a candidate fused preset (default: shipped)")
    parser.add_argument("--out", type=Path, help="keep the sweep folders here")
    parser.add_argument("--from", dest="from_dir", type=Path, help="read sweeps kept by --out")
    args = parser.parse_args()
    worst: dict[str, float] = {}
    outage: dict[str, bool] = {}
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        for name in args.experiments:
            if args.from_dir is not None:
                runs = read_runs(args.from_dir / name, args.seeds)
            else:
                runs, wall = sweep_runs(name, args.seeds, args.workers, out, args.fused)
                print(f"\n{name}: {len(runs)} seeds in {wall:.0f} s wall ({args.workers} workers)")
            worst[name], ok = table(name, runs)
            if ok is not None:
                outage[name] = ok
    print("\nfused / best single filter, worst seed: "
          + ", ".join(f"{k} {v:.3f}" for k, v in worst.items()))  # fmt: skip
    if outage:
        print("fused <= ekf_vo inside the outage on every seed: "
              + ", ".join(f"{k} {'yes' if v else 'no'}" for k, v in outage.items()))  # fmt: skip
    print(f"fused_over_best_worst {max(worst.values()):.3f} ratio")


if __name__ == "__main__":
    main()
