"""The wheel a user installs carries everything ``vinenav`` needs: the shipped configurations
(experiments, filters, scenarios) and the report templates, with no path into the checkout."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

from tests.conftest import REPO_ROOT


def run(*args: object, **kwargs: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(a) for a in args], capture_output=True, text=True, timeout=600, check=False, **kwargs
    )


def test_the_wheel_runs_the_default_experiment_outside_the_checkout(tmp_path: Path):
    built = run(sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                "-w", tmp_path / "dist", REPO_ROOT)  # fmt: skip
    assert built.returncode == 0, built.stderr
    (wheel,) = (tmp_path / "dist").glob("vinenav-*.whl")
    venv = tmp_path / "venv"
    assert run(sys.executable, "-m", "venv", "--without-pip", venv).returncode == 0
    python = venv / "bin" / "python"
    installed = run(sys.executable, "-m", "pip", "--python", python, "install", "--no-deps",
                    "--no-index", wheel)  # fmt: skip
    assert installed.returncode == 0, installed.stderr
    # The dependencies are this environment's (the lock's); vinenav itself only the wheel's.
    site = run(python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])")
    deps = sysconfig.get_paths()["purelib"]
    (Path(site.stdout.strip()) / "lock_dependencies.pth").write_text(deps + "\n")
    where = run(python, "-c", "import vinenav; print(vinenav.__file__)", cwd=tmp_path)
    assert Path(where.stdout.strip()).is_relative_to(venv), where.stdout + where.stderr
    env = {**os.environ, "VINENAV_CACHE": str(tmp_path / "cache")}
    out = tmp_path / "report"
    result = run(venv / "bin" / "vinenav", "experiment", "--set", "duration_s=2",
                 "--set", "camera=false", "--out", out, cwd=tmp_path, env=env)  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["experiment"] == "thesis_replica"
    assert summary["estimates"]["ekf_gps"]["vs_truth"]["ate"]["rmse"] < 0.1
    assert (out / "index.html").is_file()
