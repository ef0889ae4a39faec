"""Photometry of two registered images: how differently they are exposed, and a normalisation.

Lucas-Kanade compares grey levels as they are: two views exposed differently (a gain, a gamma,
vignetting, as a real camera's auto-exposure and a zoom's aperture make them) pull its tracks.
:func:`exposure_mismatch` tells a second exposure from a second rendering of the same scene;
:func:`normalise_contrast` removes gain, offset and slow shading before tracking.
"""

from __future__ import annotations

import cv2
import numpy as np

#: Contrast normalisation before tracking: the neighbourhood's width (Gaussian standard
#: deviation, target pixels), the floor added to its standard deviation (grey levels) and the
#: grey levels per standard deviation out.
NORMALISE_SIGMA_PX = 8.0
NORMALISE_FLOOR = 4.0
NORMALISE_GAIN = 30.0
#: Two registered images whose local means differ by more than this (relative, see
#: :func:`exposure_mismatch`, over neighbourhoods of this width, pixels) are tracked normalised.
EXPOSURE_TOLERANCE = 0.04
EXPOSURE_SIGMA_PX = 16.0


def normalise_contrast(
    image: np.ndarray, valid: np.ndarray | None = None, sigma_px: float | None = None
) -> np.ndarray:
    """Local contrast normalisation of a grey image, 8-bit out.

    Each pixel less the Gaussian-weighted mean of its neighbourhood (standard deviation
    ``sigma_px``, default :data:`NORMALISE_SIGMA_PX`), over the neighbourhood's standard
    deviation plus :data:`NORMALISE_FLOOR` (so that noise in flat regions is not blown up),
    mapped to 128 + :data:`NORMALISE_GAIN` per unit. Gain, offset and shading that varies slowly
    over ``sigma_px`` cancel; texture keeps its shape. ``valid`` (a 0/1 float image) restricts
    the neighbourhoods to the pixels that hold data (a rectified image's black border counts for
    nothing; it comes out at 128).
    """
    sigma_px = NORMALISE_SIGMA_PX if sigma_px is None else sigma_px
    f = image.astype(np.float32)
    v = np.ones_like(f) if valid is None else valid.astype(np.float32)
    weight = cv2.GaussianBlur(v, (0, 0), sigma_px) + 1e-6
    mean = cv2.GaussianBlur(f * v, (0, 0), sigma_px) / weight
    d = (f - mean) * v
    std = np.sqrt(cv2.GaussianBlur(d * d, (0, 0), sigma_px) / weight)
    out = 128.0 + NORMALISE_GAIN * d / (std + NORMALISE_FLOOR)
    return np.clip(out, 0, 255).astype(np.uint8)


def exposure_mismatch(target: np.ndarray, warped: np.ndarray, valid: np.ndarray) -> float:
    """How differently two registered grey images are exposed (0: alike; 0.1: 10%).

    The Gaussian-weighted local means (:data:`EXPOSURE_SIGMA_PX`) of both over the ``valid``
    part (a 0/1 float image) are compared where that part is well inside: the 95th percentile
    of their relative difference (means below 10 grey levels count as 10). Texture averages out
    over the neighbourhoods; gain, offset, gamma and shading that differ do not.
    """
    v = valid.astype(np.float32)
    weight = cv2.GaussianBlur(v, (0, 0), EXPOSURE_SIGMA_PX)
    inner = (weight > 0.9) & (v > 0)
    if inner.sum() < 100:
        return 0.0
    a = cv2.GaussianBlur(target.astype(np.float32) * v, (0, 0), EXPOSURE_SIGMA_PX)[inner]
    b = cv2.GaussianBlur(warped.astype(np.float32) * v, (0, 0), EXPOSURE_SIGMA_PX)[inner]
    w = weight[inner]
    a, b = a / w, b / w
    return float(np.percentile(np.abs(a - b) / np.maximum(a, 10.0), 95))
