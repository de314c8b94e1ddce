"""Wall time of ``vinenav tune`` on robot_localization's test2.bag: one process vs a local Dask
cluster of 2 workers (the same search, the same result).

Each variant runs ``--rounds`` rounds of the compass search from robot_localization's own EKF
parameters (about 19 filter runs per round); the two tuned factor sets are compared. The last
line printed is ``tune_speedup_2_workers X x`` (one-process wall time / cluster wall time).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from vinenav.pipeline.tune import TuneRequest, run_tune

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "robot_localization"


def _run(workers: int, rounds: int, folder: Path) -> tuple[float, dict[str, float]]:
    """Wall seconds of one tuning run and its factors."""
    out = folder / f"tuned_{workers}.yaml"
    request = TuneRequest(
        [DATA / "test2.bag"],
        DATA / "test_ekf_localization_node_bag2.yaml",
        out,
        out.with_suffix(".report.json"),
        workers=workers,
        max_rounds=rounds,
        overwrite=True,
    )
    start = time.perf_counter()
    outcome = run_tune(request)
    return time.perf_counter() - start, outcome.report["factors"]


def main() -> None:
    """Time both variants and print the speed-up."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        single_s, single = _run(0, args.rounds, folder)
        cluster_s, cluster = _run(2, args.rounds, folder)
    if json.dumps(single, sort_keys=True) != json.dumps(cluster, sort_keys=True):
        raise SystemExit(f"the two runs disagree: {single} vs {cluster}")
    print(f"one process: {single_s:.1f} s, local cluster of 2 workers: {cluster_s:.1f} s")
    print(f"tune_speedup_2_workers {single_s / cluster_s:.2f} x")


if __name__ == "__main__":
    main()
