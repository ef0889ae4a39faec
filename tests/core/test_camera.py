"""Camera model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.core.camera import Camera
from hbvs.core.errors import GeometryError


def test_from_fov():
    cam = Camera.from_fov(640, 480, 60.0)
    assert cam.alpha_x == pytest.approx(320 / math.tan(math.radians(30)))
    assert cam.principal_point == (319.5, 239.5)
    assert math.degrees(cam.hfov) == pytest.approx(60.0)
    assert not cam.has_distortion


@pytest.mark.parametrize(
    "K", [np.eye(2), np.diag([-1.0, 1.0, 1.0]), np.array([[1, 0, 0], [0, 1, 0], [0, 0, 2.0]])]
)
def test_bad_matrices_are_rejected(K):
    with pytest.raises(GeometryError):
        Camera(640, 480, K)


def test_bad_distortion_is_rejected():
    with pytest.raises(GeometryError, match="distortion"):
        Camera(640, 480, np.eye(3), np.zeros(3))
    K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    with pytest.raises(GeometryError, match="not those of a lens"):
        Camera(640, 480, K, np.array([1.0e308, 0, 0, 0, 0]))
    wide = Camera(640, 480, K, np.array([-0.3, 0.1, 0, 0, 0, 2.0, 30.0, -45.0]))  # rational model
    assert wide.has_distortion
