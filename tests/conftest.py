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


@pytest.fixture
def shared_data() -> Path:
    """The shared real-data folder; skipped (with the reason) only where absent, never on CI."""
    if not SHARED_DATA.is_dir():
        if os.environ.get("CI"):
            pytest.fail(f"shared data folder {SHARED_DATA} is missing on CI")
        pytest.skip(f"shared data folder {SHARED_DATA} is absent on this machine")
    return SHARED_DATA


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
