"""The page of a sweep: ATE RMSE per seed and the mean with its 95 % confidence interval."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vinenav.evaluation.result import ExperimentResult, reference_of_key
from vinenav.output_files import write_bytes
from vinenav.report.html import template_environment

TEMPLATE = "sweep.html.j2"


def sweep_rows(runs: dict[int, ExperimentResult], key: str) -> tuple[list[str], list[list[str]]]:
    """Estimate names and one row per seed of ATE RMSE (m) against the reference of ``key``
    (``vs_truth``…)."""
    reference = reference_of_key(key)
    rmse = {
        seed: {name: result.ate_rmse(name, reference) for name in result.estimates}
        for seed, result in runs.items()
    }
    names = sorted({n for by_name in rmse.values() for n, v in by_name.items() if v is not None})
    rows = []
    for seed, by_name in rmse.items():
        values = [by_name.get(name) for name in names]
        rows.append([str(seed), *("–" if v is None else f"{v:.4f}" for v in values)])
    return names, rows


def write_sweep_report(
    out_dir: Path, name: str, runs: dict[int, ExperimentResult], aggregate: dict[str, Any]
) -> Path:
    """Write ``out_dir/index.html`` for a sweep (static, no external resources)."""
    keys = sorted({k for by_key in aggregate.values() for k in by_key})
    tables = []
    for key in keys:
        names, rows = sweep_rows(runs, key)
        stats = [aggregate[n][key] for n in names]
        tables.append({"key": key, "names": names, "rows": rows, "stats": stats})
    html = (
        template_environment()
        .get_template(TEMPLATE)
        .render({"name": name, "seeds": list(runs), "tables": tables})
    )
    return write_bytes(out_dir / "index.html", html.encode("utf-8"))
