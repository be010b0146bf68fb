"""Shared test fixtures: paths, and the ../shared data that some tests read in place."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("TREMOR_EXO_SHARED", ROOT.parent / "shared"))


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return ROOT


def shared_path(*parts: str) -> Path:
    """A path inside ../shared, or skip the test with the reason where it is absent."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"{path} not found: ../shared is absent (a user's clone); this test needs it")
    return path


@pytest.fixture(scope="session")
def broad_dir() -> Path:
    return shared_path("data", "broad")


@pytest.fixture(scope="session")
def endrei_dir() -> Path:
    return shared_path("data", "endrei2025")
