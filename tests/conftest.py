"""Shared test configuration: hypothesis profiles and paths to the real recordings."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("dev", max_examples=20, deadline=None)
settings.register_profile(
    "ci", max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("long", max_examples=500, deadline=None)  # on demand, e.g. to hunt with tests/test_fuzz.py
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))

PROJECT_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("TFS_SHARED_DATA", PROJECT_ROOT.parent / "shared" / "data"))


@pytest.fixture
def shared_data() -> Path:
    """The full public datasets (../shared/data); tests that need them skip where they are absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"full datasets not found at {SHARED_DATA} (set TFS_SHARED_DATA); bundled data covers the rest")
    return SHARED_DATA
