"""The page of a sweep: ATE RMSE per seed and the mean with its 95 % confidence interval."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vinenav.output_files import write_bytes
from vinenav.report.html import template_environment

TEMPLATE = "sweep.html.j2"


def sweep_rows(runs: dict[int, dict[str, Any]], key: str) -> tuple[list[str], list[list[str]]]:
    """Estimate names and one row per seed of ATE RMSE (m) against reference ``key``."""
    names = sorted({n for s in runs.values() for n, e in s["estimates"].items() if key in e})
    rows = []
    for seed, summary in runs.items():
        cells = []
        for name in names:
            entry = summary["estimates"].get(name, {})
            cells.append(f"{entry[key]['ate']['rmse']:.4f}" if key in entry else "–")
        rows.append([str(seed), *cells])
    return names, rows


def write_sweep_report(
    out_dir: Path, name: str, runs: dict[int, dict[str, Any]], aggregate: dict[str, Any]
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
