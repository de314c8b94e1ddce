"""Shared fixtures: the real recorded data in ``../shared/data`` (beside the repository)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO_ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The folder of real test data; tests that need it skip (with the reason) if it is absent,
    and fail under CI (``CI=true``), where the data must be there."""
    if not SHARED_DATA.is_dir():
        if os.environ.get("CI") == "true":
            pytest.fail(f"real data folder {SHARED_DATA} is absent (CI=true)")
        pytest.skip(f"real data folder {SHARED_DATA} is absent")
    return SHARED_DATA
