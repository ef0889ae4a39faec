"""Shared fixtures: the conventions page's check camera, the shared data folder."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from hbvs.geometry import intrinsic_matrix

from .support import ALPHA, SHARED_DATA


@pytest.fixture
def K_check() -> np.ndarray:
    return intrinsic_matrix(ALPHA, ALPHA, 0.0, 0.0)


def pytest_collection_modifyitems(config, items):
    """Tests that need ``../shared/data`` are marked skipped, with the reason, only on a machine
    without it; on CI (where it is always present) its absence is an error, never a skip."""
    if SHARED_DATA.is_dir() or os.environ.get("CI"):
        return
    absent = pytest.mark.skipif(True, reason=f"shared data folder {SHARED_DATA} is absent here")
    for item in items:
        if "shared_data" in getattr(item, "fixturenames", ()):
            item.add_marker(absent)


@pytest.fixture
def shared_data() -> Path:
    """The shared real-data folder (``HBVS_SHARED_DATA`` overrides its place)."""
    if not SHARED_DATA.is_dir():
        pytest.fail(f"shared data folder {SHARED_DATA} is missing (CI must have it)")
    return SHARED_DATA


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
