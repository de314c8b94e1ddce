"""Helpers shared by the benchmark scripts: timing commands and reading their peak memory."""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def run_timed(cmd: list[str], timeout_s: float = 1800.0) -> tuple[float, float]:
    """Run ``cmd`` once in a fresh process; return (wall seconds, peak RSS of that process in MiB).

    Peak RSS is read with ``wait4`` so that it belongs to this one child only.
    """
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = start + timeout_s
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.perf_counter() > deadline:
            proc.kill()
            raise TimeoutError(f"{cmd[0]} took longer than {timeout_s} s")
        time.sleep(0.005)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        err = proc.stderr.read().decode() if proc.stderr else ""
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {err[-2000:]}")
    rss_mib = usage.ru_maxrss / 1024.0 if sys.platform != "darwin" else usage.ru_maxrss / 2**20
    return wall, rss_mib


def median_of(cmds: list[list[str]], repeats: int) -> tuple[float, float]:
    """Median over ``repeats`` runs of the total wall time of ``cmds`` run one after another, and
    the largest peak RSS (MiB) seen in any of them."""
    totals, peak = [], 0.0
    for _ in range(repeats):
        total = 0.0
        for cmd in cmds:
            wall, rss = run_timed(cmd)
            total += wall
            peak = max(peak, rss)
        totals.append(total)
    return statistics.median(totals), peak


def self_peak_rss_mib() -> float:
    """Peak RSS of the current process, MiB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
