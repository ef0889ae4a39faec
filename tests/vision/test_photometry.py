"""Exposure mismatch and contrast normalisation of registered images (issue 22)."""

from __future__ import annotations

import numpy as np
import pytest

from hbvs.core.imageio import read_image
from hbvs.vision.photometry import NORMALISE_SIGMA_PX, exposure_mismatch, normalise_contrast

from ..support import DATA


def photo() -> np.ndarray:
    """The graffiti photo (grey), a real exposure of a textured wall."""
    return read_image(DATA / "oxford_graffiti" / "img1.png", grey=True)


def test_contrast_normalisation_cancels_exposure_and_shading():
    img = photo()[100:340, 100:420].astype(float)
    h, w = img.shape
    ys, xs = np.mgrid[0:h, 0:w]
    shading = 1.0 - 0.25 * ((xs - w / 2) ** 2 + (ys - h / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
    exposed = np.clip(0.7 * img * shading + 20.0, 0, 255).astype(np.uint8)
    a = normalise_contrast(img.astype(np.uint8)).astype(float)
    b = normalise_contrast(exposed).astype(float)
    grey_gap = np.abs(img - exposed).mean()
    assert grey_gap > 20  # the exposure moved the grey levels by that much
    assert np.abs(a - b).mean() < 3.0  # and the normalised images agree to a few levels


def test_contrast_normalisation_ignores_what_lies_outside_the_valid_part():
    img = photo()[100:340, 100:420]
    valid = np.ones(img.shape, np.float32)
    valid[:, :120] = 0.0  # a rectified image's black border
    bordered = (img * valid).astype(np.uint8)
    masked = normalise_contrast(bordered, valid).astype(float)
    unmasked = normalise_contrast(bordered).astype(float)
    whole = normalise_contrast(img).astype(float)
    near = slice(122, 122 + round(NORMALISE_SIGMA_PX))  # the columns just inside the border
    assert np.all(masked[:, :120] == 128)
    # beside the border the black pulls the unmasked normalisation; the masked one is far closer
    # to the image without a border than the unmasked one is
    gap_masked = np.abs(masked[:, near] - whole[:, near]).mean()
    gap_unmasked = np.abs(unmasked[:, near] - whole[:, near]).mean()
    assert gap_masked < 0.5 * gap_unmasked


def test_exposure_mismatch_tells_a_second_exposure_from_a_second_rendering(rng):
    # noise and texture average out; a gain of 0.85 or shading of 15% at the corners do not
    img = photo()[100:340, 100:420].astype(float)
    valid = np.ones(img.shape, np.float32)
    again = np.clip(img + rng.normal(0.0, 2.0, img.shape), 0, 255).astype(np.uint8)
    darker = np.clip(0.85 * img, 0, 255).astype(np.uint8)
    h, w = img.shape
    ys, xs = np.mgrid[0:h, 0:w]
    r2 = ((xs - w / 2) ** 2 + (ys - h / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
    shaded = np.clip(img * (1.0 - 0.15 * r2), 0, 255).astype(np.uint8)
    base = img.astype(np.uint8)
    assert exposure_mismatch(base, again, valid) < 0.01
    assert exposure_mismatch(base, darker, valid) == pytest.approx(0.15, abs=0.02)
    assert exposure_mismatch(base, shaded, valid) > 0.08
