"""Image pairs that model a real camera's optics, with exact ground truth.

A photo stands for the scene (a flat, textured surface). A camera of ``size`` pixels sees it
through a similarity (zoom about the centre, a turn, a shift): the scene is resampled four
times finer than the sensor and area-averaged, then blurred by the lens (a Gaussian whose width
grows with the zoom, as a zoom lens defocuses at the long end), shaded towards the edges
(vignetting), exposed (gain and gamma), given shot and read noise at the sensor's own scale, and
JPEG-compressed. A small radial distortion that no calibration models is applied to the wide and
the long end differently, as a zoom lens does. The ground truth maps target pixels to current
pixels of the distortion-free projection; the distortion (at most 0.6 px at the corners) is
what a real pair has that no homography can absorb, and it hurts every estimator alike.

The pairs are the kind of the Oxford "boat" and "bark" sequences (zoom and rotation) that the
issue's real pairs came from; none of them is used to tune the estimator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

#: Supersampling of the scene before area-averaging to the sensor.
SUPERSAMPLE = 4


@dataclass(frozen=True)
class Optics:
    """One exposure of one camera.

    Attributes
    ----------
    zoom : float
        Magnification relative to a view that just fills the frame with the photo.
    turn_deg : float
        In-plane rotation of the view, degrees.
    shift_px : tuple of float
        Shift of the view's centre, sensor pixels.
    blur_px : float
        Lens blur (Gaussian standard deviation), sensor pixels.
    gain, gamma : float
        Exposure: ``out = 255 (gain I / 255) ** gamma``.
    vignette : float
        Brightness lost at the image corners (0 to 1), falling off with the squared radius.
    k1 : float
        Radial distortion of normalised radius (``r' = r (1 + k1 r^2)``, ``r`` = 1 at the corner).
    read_noise : float
        Read noise, grey levels (standard deviation).
    full_well : float
        Electrons at grey level 255 (shot noise: a Poisson count).
    jpeg_quality : int
        JPEG quality (0 to 100), or 0 for none.
    """

    zoom: float = 1.0
    turn_deg: float = 0.0
    shift_px: tuple[float, float] = (0.0, 0.0)
    blur_px: float = 0.7
    gain: float = 1.0
    gamma: float = 1.0
    vignette: float = 0.15
    k1: float = 0.0
    read_noise: float = 1.5
    full_well: float = 4000.0
    jpeg_quality: int = 90


def similarity(scale: float, turn_deg: float, src_centre, dst_centre) -> np.ndarray:
    """About ``src_centre``: turn by ``turn_deg`` and scale; then move to ``dst_centre``."""
    c = scale * math.cos(math.radians(turn_deg))
    s = scale * math.sin(math.radians(turn_deg))
    to_origin = np.array([[1, 0, -src_centre[0]], [0, 1, -src_centre[1]], [0, 0, 1.0]])
    turn = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    to_dst = np.array([[1, 0, dst_centre[0]], [0, 1, dst_centre[1]], [0, 0, 1.0]])
    return to_dst @ turn @ to_origin


def view_map(photo_size: tuple[int, int], size: tuple[int, int], optics: Optics) -> np.ndarray:
    """The homography from photo pixels to the (distortion-free) sensor pixels of ``optics``."""
    w0, h0 = photo_size
    w, h = size
    scale = 1.05 * max(w / w0, h / h0) * optics.zoom
    centre = ((w - 1) / 2 + optics.shift_px[0], (h - 1) / 2 + optics.shift_px[1])
    return similarity(scale, optics.turn_deg, ((w0 - 1) / 2, (h0 - 1) / 2), centre)


def _distortion_maps(size: tuple[int, int], k1: float) -> tuple[np.ndarray, np.ndarray]:
    """For each distorted sensor pixel, where it comes from in the distortion-free image."""
    w, h = size
    c = np.array([(w - 1) / 2, (h - 1) / 2])
    r0 = float(np.hypot(*c))
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    dx, dy = (xs - c[0]) / r0, (ys - c[1]) / r0
    # invert r' = r (1 + k1 r^2) by a few fixed-point steps (|k1| is small)
    rd2 = dx * dx + dy * dy
    f = np.ones_like(rd2)
    for _ in range(5):
        f = 1.0 / (1.0 + k1 * rd2 * f * f)
    return (c[0] + dx * f * r0).astype(np.float32), (c[1] + dy * f * r0).astype(np.float32)


def expose(
    photo: np.ndarray, size: tuple[int, int], optics: Optics, rng: np.random.Generator
) -> np.ndarray:
    """What the camera of ``optics`` records of ``photo`` (8-bit grey), see the module."""
    w, h = size
    A = view_map(photo.shape[1::-1], size, optics)
    k = SUPERSAMPLE
    S = np.array([[k, 0, (k - 1) / 2], [0, k, (k - 1) / 2], [0, 0, 1.0]])
    big = cv2.warpPerspective(
        photo.astype(np.float32),
        S @ A,
        (k * w, k * h),
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REFLECT,
    )
    img = cv2.resize(big, (w, h), interpolation=cv2.INTER_AREA)
    if optics.blur_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), optics.blur_px)
    if optics.k1:
        mx, my = _distortion_maps(size, optics.k1)
        img = cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    ys, xs = np.mgrid[0:h, 0:w]
    r2 = ((xs - (w - 1) / 2) ** 2 + (ys - (h - 1) / 2) ** 2) / (
        ((w - 1) / 2) ** 2 + ((h - 1) / 2) ** 2
    )
    img = img * (1.0 - optics.vignette * r2)
    img = 255.0 * np.clip(optics.gain * img / 255.0, 0.0, 1.0) ** optics.gamma
    electrons = rng.poisson(np.clip(img, 0, None) * optics.full_well / 255.0)
    img = electrons * 255.0 / optics.full_well + rng.normal(0.0, optics.read_noise, img.shape)
    out = np.clip(np.round(img), 0, 255).astype(np.uint8)
    if optics.jpeg_quality:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, optics.jpeg_quality])
        assert ok
        out = cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)
    return out


def optics_pair(
    photo: np.ndarray,
    size: tuple[int, int],
    target: Optics,
    current: Optics,
    seed: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Target and current images of ``photo`` and the true ``H_cur_from_target`` (pixels)."""
    rng = np.random.default_rng(seed)
    A_t = view_map(photo.shape[1::-1], size, target)
    A_c = view_map(photo.shape[1::-1], size, current)
    H = A_c @ np.linalg.inv(A_t)
    return expose(photo, size, target, rng), expose(photo, size, current, rng), H / H[2, 2]


def zoom_sequence(zoom: float, turn_deg: float, seed: int) -> tuple[Optics, Optics]:
    """A wide view and a zoomed, turned one of a zoom lens, their exposures drawn from ``seed``.

    The long end is blurrier (defocus grows with the focal length), exposed differently (the
    aperture and the auto-exposure change), and distorted less than the wide end.
    """
    rng = np.random.default_rng(seed)
    wide = Optics(
        blur_px=float(rng.uniform(0.5, 0.8)),
        gain=float(rng.uniform(0.9, 1.1)),
        gamma=float(rng.uniform(0.9, 1.1)),
        k1=-0.004,
    )
    long = Optics(
        zoom=zoom,
        turn_deg=turn_deg,
        shift_px=(float(rng.uniform(-8, 8)), float(rng.uniform(-8, 8))),
        blur_px=float(wide.blur_px * (1.0 + 0.5 * (zoom - 1.0)) * rng.uniform(0.9, 1.3)),
        gain=float(rng.uniform(0.75, 1.25)),
        gamma=float(rng.uniform(0.85, 1.15)),
        vignette=float(rng.uniform(0.05, 0.25)),
        k1=-0.001,
        jpeg_quality=int(rng.integers(80, 95)),
    )
    return wide, long


def zoom_lens_pair(
    photo: np.ndarray,
    name: str,
    zoom: float,
    turn_deg: float,
    direction: str,
    size: tuple[int, int],
    offset: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The zoom-lens pair of the tests and of ``benchmarks/accuracy_optics.py``.

    ``direction`` ``"in"``: the wide view is the target, the zoomed one the current image;
    ``"out"``: the reverse. The exposures come from a seed made of the photo's ``name``, the
    zoom, the turn and ``offset`` (another offset, other exposures of the same views).
    """
    seed = sum(map(ord, name)) + int(10 * zoom) * 100 + round(turn_deg) + offset
    wide, long = zoom_sequence(zoom, turn_deg, seed)
    target, current = (wide, long) if direction == "in" else (long, wide)
    return optics_pair(photo, size, target, current, seed)
