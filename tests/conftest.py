"""Shared fixtures: the small real data vendored in ``tests/data`` and the large real data in
``../shared/data`` (beside the repository)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
TEST_DATA = REPO_ROOT / "tests" / "data"
SHARED_DATA = REPO_ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def test_data() -> Path:
    """Small, permissively licensed real recordings shipped with the tests (see its README)."""
    return TEST_DATA


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The large real data folder (image sequences, KITTI). Under CI (``CI`` set) its absence
    fails the test; elsewhere the test is skipped with the reason."""
    if not SHARED_DATA.is_dir():
        message = f"real data folder {SHARED_DATA} is absent"
        if os.environ.get("CI"):
            pytest.fail(f"{message}; CI must have ../shared/data beside the clone")
        pytest.skip(message)
    return SHARED_DATA
