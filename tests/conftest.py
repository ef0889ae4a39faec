"""Shared fixtures: the conventions page's check camera, the real data, a rendered world.

The suite runs with Ctrl-C as a terminal has it. A shell starts a background job (``cmd &``
without job control) with SIGINT ignored, and that is inherited: hbvs then leaves SIGINT alone
on purpose (as under ``nohup``), and the tests that press Ctrl-C on it would test nothing. So
an ignored SIGINT is given back its default, here and so in every process the tests start.
"""

from __future__ import annotations

import signal
from pathlib import Path

import cv2
import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.core.camera_files import save_camera
from hbvs.core.geometry import Pose, intrinsic_matrix
from hbvs.sim.build import build_camera, build_scene
from hbvs.sim.render import Renderer, SensorEffects

from .support import ALPHA, DATA

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def K_check() -> np.ndarray:
    return intrinsic_matrix(ALPHA, ALPHA, 0.0, 0.0)


@pytest.fixture
def real_data() -> Path:
    """The real images with ground truth that ship with the tests (``tests/data``)."""
    return DATA


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """A rendered scene (the default config), its target image and calibration on disk."""
    d = tmp_path_factory.mktemp("world")
    cfg = resolve_config()
    camera = build_camera(cfg)
    renderer = Renderer(
        build_scene(cfg).scene, camera, SensorEffects(noise_std=2.0), np.random.default_rng(0)
    )
    cv2.imwrite(str(d / "target.png"), renderer.render(Pose(0.0, 0.0, 0.0)))
    save_camera(camera, d / "camera.yaml")
    return d, renderer
