"""``vinenav simulate`` as a user runs it: a separate process, exit codes, one-line errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from vinenav.io.rosbag.read import list_topics, read_bag_metadata


def vinenav(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "vinenav", *map(str, args)],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip


def test_preset_run_records_a_bag_and_prints_the_rates(tmp_path: Path):
    out = tmp_path / "RUN"
    proc = vinenav("simulate", "--preset", "row_uturn", "--out", out, "--seed", "3",
                   "--duration", "1", "--no-camera")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "/imu/data" in proc.stdout and "real-time factor" in proc.stdout
    assert "/camera/color/image_raw" not in list_topics(out)
    assert read_bag_metadata(out)["seed"] == "3"
    assert (out / "metadata.yaml").is_file() and (out / "landmarks.csv").is_file()
    again = vinenav("simulate", "--preset", "row_uturn", "--out", out, "--duration", "1")
    assert again.returncode == 2
    assert "already exists" in again.stderr


def test_bad_scenario_is_one_line_naming_the_field(tmp_path: Path):
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text("vineyard:\n  rows:\n    spacing_m: -1\n", encoding="utf-8")
    proc = vinenav("simulate", scenario, "--out", tmp_path / "RUN")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert lines == [
        f"vinenav: error: {scenario}: field 'vineyard.rows.spacing_m': must be > 0, got -1"
    ]
    proc = vinenav("simulate", "--preset", "nope", "--out", tmp_path / "RUN")
    assert (
        proc.returncode == 2
        and "known: gnss_outage, row_uturn, row_uturn_short, serpentine, thesis_straight"
        in proc.stderr
    )
    assert not (tmp_path / "RUN").exists()
