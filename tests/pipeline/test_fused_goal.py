"""Issue #17's goal on one unseen seed: is the fused filter as good as its best input?

The gnss_outage experiment shortened (camera on, the shipped filters and fused preset): 16 s and
6.4 m of drive, 4 m (about 10 s) of it under a closed canopy with no RTK fix. Seed 12 is outside
both the seeds the fused preset was tuned on (0-3) and those of the README's sweep (4-11).

The goal itself (fused ATE <= 1.1x the best single filter) is NOT met, here or in the sweeps
(README, "Fused filter"): on this run fused / ekf_vo measured 1.16 (1.33 with the preset before
GNSS x32 / IMU x1e4), so the bound asserted is the measured value with margin, 1.3; the test
fails if the fused filter gets worse. Inside the outage the goal (<= ekf_vo's max error) holds
on this run (measured 0.98x) and is asserted with a 10 % margin: it does not hold on every seed
of the full experiment (README). The 16 s run takes about 26 s (the camera renders).
"""

from __future__ import annotations

from pathlib import Path

from vinenav.pipeline.experiment import ExperimentRequest, run_experiment
from vinenav.pipeline.experiment_config import CONFIGS_DIR, apply_settings, load_experiment

SEED = 12
SHORT_OUTAGE = {
    "seed": SEED,
    "duration_s": 16.0,
    "groundtruth_methods": [],
    "alignments": ["posyaw"],
    "re_lengths_m": [0.5],
    "scenario.overrides": {
        # The rows start at x = 0: the canopy covers their first 4 m.
        "plan": {"start_x_m": -1.0, "distance_m": 6.4},
        "vineyard": {"canopy_cover": [{"gap": 0, "x_start_m": 0.0, "x_end_m": 4.0}]},
        "sensors": {"gnss": {"fix_reacquire_s": 0.0}},
    },
}
# Measured on seed 12 (README, "Fused filter"): fused / best 1.16, in-outage fused / ekf_vo 0.98;
# with the visual odometry's second guided search 1.18 and 0.96.
ATE_RATIO_BOUND = 1.3
OUTAGE_RATIO_BOUND = 1.1


def test_fused_against_its_best_input_through_an_outage(tmp_path: Path):
    config = apply_settings(
        load_experiment(CONFIGS_DIR / "experiments" / "gnss_outage.yaml"), SHORT_OUTAGE
    )
    request = ExperimentRequest(
        config=config, out_dir=tmp_path / "outage", write_report=False, cache_dir=tmp_path / "cache"
    )
    result = run_experiment(request).result
    ate = {name: result.ate_rmse(name, "truth") for name in ("ekf_gps", "ekf_vo", "ekf_fused")}
    best = min(ate["ekf_gps"], ate["ekf_vo"])
    assert ate["ekf_fused"] <= ATE_RATIO_BOUND * best, ate
    degraded = result.gnss_degraded
    assert degraded is not None and degraded.seconds >= 8.0
    worst = degraded.max_error_m
    assert worst["ekf_fused"] <= OUTAGE_RATIO_BOUND * worst["ekf_vo"], worst
    # GNSS helps outside the outage and VO inside it: the fused filter is far from the GPS one.
    assert worst["ekf_fused"] <= 0.5 * worst["ekf_gps"], worst
