"""Real images with ground truth (tests/data): the Oxford graffiti wall."""

from __future__ import annotations

import numpy as np
import pytest

from hbvs.core.camera import Camera
from hbvs.core.geometry import transfer_distance
from hbvs.core.imageio import read_image
from hbvs.vision.estimator import EstimatorParams, estimate_pair


@pytest.mark.slow
@pytest.mark.parametrize(("k", "limit_px"), [(2, 1.5), (3, 4.0)])
@pytest.mark.parametrize(
    ("features", "refine"), [(2000, 1), (4000, 1), (4000, 0)], ids=["default", "4000", "4000-raw"]
)
def test_graffiti_corner_transfer_against_ground_truth(real_data, k, limit_px, features, refine):
    folder = real_data / "oxford_graffiti"
    img1 = read_image(folder / "img1.png")
    imgk = read_image(folder / f"img{k}.png")
    H_true = np.loadtxt(folder / f"H1to{k}p")
    h, w = img1.shape[:2]
    camera = Camera.from_fov(w, h, 60.0)  # intrinsics do not enter the homography
    params = EstimatorParams(features={"max_features": features}, refine_passes=refine)
    est = estimate_pair(img1, imgk, camera, params)
    corners = camera.corners()
    err = transfer_distance(est.H_pixels, H_true, corners)
    assert err <= limit_px
    if refine:  # the rectify-and-track pass removes most of the perspective bias
        assert err <= 1.0
