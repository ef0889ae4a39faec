"""The simulated scene: textured planes (a newspaper-like wall, an optional checkerboard rig).

Texture pixel ``(i, j)`` (column, row; pixel centres) of a plane lies at
``origin + i u / ppm + j v / ppm`` in the target frame, with ``u`` along the texture's rows,
``v`` down its columns (the world's +y is down, like the camera's), ``ppm`` pixels per metre.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from hbvs.core.errors import InputError
from hbvs.core.imageio import read_image
from hbvs.sim.world import Wall

_FONTS = (
    cv2.FONT_HERSHEY_SIMPLEX,
    cv2.FONT_HERSHEY_DUPLEX,
    cv2.FONT_HERSHEY_COMPLEX,
    cv2.FONT_HERSHEY_TRIPLEX,
)
_LETTERS = np.array(list("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"))


def _words(rng: np.random.Generator, n: int) -> str:
    return " ".join("".join(rng.choice(_LETTERS, rng.integers(2, 9))) for _ in range(n))


def _photo(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """A smooth random 'photograph': blurred noise at a few scales, full contrast."""
    img = np.zeros((h, w), np.float32)
    for scale in (4, 12, 40):
        small = rng.normal(size=(max(2, h // scale), max(2, w // scale))).astype(np.float32)
        img += cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC) * scale**0.5
    img -= img.min()
    img /= max(float(img.max()), 1e-6)
    return (30 + 200 * img).astype(np.uint8)


def photo_texture(width_px: int, height_px: int, seed: int = 0) -> np.ndarray:
    """A deterministic smooth random "photograph" (blurred noise at a few scales), 8-bit grey."""
    return _photo(np.random.default_rng(seed), height_px, width_px)


def newspaper_texture(width_px: int, height_px: int, seed: int = 0) -> np.ndarray:
    """A deterministic newspaper-like page: columns of text, headlines, photos, rules.

    Pages are made once per process and size and seed (a sweep builds the same wall for every
    run); each call returns its own copy.

    Parameters
    ----------
    width_px, height_px : int
        Size of the texture, pixels.
    seed : int
        The same seed gives the same page, pixel for pixel.

    Returns
    -------
    numpy.ndarray
        8-bit grey image, ``height_px x width_px``.
    """
    return newspaper_page(width_px, height_px, seed).copy()


def newspaper_page(width_px: int, height_px: int, seed: int = 0) -> np.ndarray:
    """The page of :func:`newspaper_texture` itself, made once and shared: read-only."""
    return _newspaper(int(width_px), int(height_px), int(seed))


@functools.lru_cache(maxsize=8)
def _newspaper(width_px: int, height_px: int, seed: int) -> np.ndarray:
    page = _make_newspaper(width_px, height_px, seed)
    page.setflags(write=False)
    return page


def _make_newspaper(width_px: int, height_px: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    page = np.full((height_px, width_px), 232, np.uint8)
    page = cv2.add(page, rng.integers(0, 12, page.shape, dtype=np.uint8))
    unit = max(width_px, height_px) / 1800.0  # sizes below are for an 1800 px wide page
    margin = int(30 * unit)
    n_cols = int(rng.integers(4, 7))
    gutter = int(18 * unit)
    col_w = (width_px - 2 * margin - (n_cols - 1) * gutter) // n_cols
    for c in range(n_cols):
        x0 = margin + c * (col_w + gutter)
        y = margin
        while y < height_px - margin:
            kind = rng.choice(["text", "text", "text", "headline", "photo", "rule"])
            if kind == "headline":
                scale = float(rng.uniform(1.1, 2.0)) * unit
                thick = int(max(1, round(rng.integers(2, 4) * unit)))
                font = int(rng.choice(_FONTS))
                text = _words(rng, int(rng.integers(1, 3))).upper()
                (tw, th), _ = cv2.getTextSize(text, font, scale, thick)
                scale *= min(1.0, col_w / max(tw, 1))
                y += int(th * 1.6)
                cv2.putText(page, text, (x0, y), font, scale, 20, thick, cv2.LINE_AA)
                y += int(10 * unit)
            elif kind == "photo":
                h = int(rng.uniform(0.5, 1.2) * col_w)
                if y + h > height_px - margin:
                    break
                page[y : y + h, x0 : x0 + col_w] = _photo(rng, h, col_w)
                y += h + int(12 * unit)
            elif kind == "rule":
                cv2.line(page, (x0, y), (x0 + col_w, y), 40, max(1, int(2 * unit)))
                y += int(10 * unit)
            else:
                scale = float(rng.uniform(0.35, 0.55)) * unit
                font = int(rng.choice(_FONTS[:2]))
                line_h = int(cv2.getTextSize("Ag", font, scale, 1)[0][1] * 1.9)
                for _ in range(int(rng.integers(4, 14))):
                    y += line_h
                    if y > height_px - margin:
                        break
                    text = _words(rng, 12)
                    (tw, _), _ = cv2.getTextSize(text, font, scale, 1)
                    while tw > col_w and " " in text:
                        text = text.rsplit(" ", 1)[0]
                        (tw, _), _ = cv2.getTextSize(text, font, scale, 1)
                    cv2.putText(page, text, (x0, y), font, scale, 25, 1, cv2.LINE_AA)
                y += int(14 * unit)
    return page


def checkerboard_texture(
    cols: int, rows: int, square_px: int, border_px: int | None = None
) -> np.ndarray:
    """A checkerboard of ``cols x rows`` inner corners with a white border, 8-bit grey."""
    border = square_px if border_px is None else border_px
    sq_x, sq_y = cols + 1, rows + 1
    board = np.indices((sq_y, sq_x)).sum(axis=0) % 2
    board = np.kron(board, np.ones((square_px, square_px))).astype(np.uint8)
    board = np.where(board == 0, 20, 235).astype(np.uint8)
    return cv2.copyMakeBorder(board, border, border, border, border, cv2.BORDER_CONSTANT, value=235)


@dataclass(frozen=True)
class TexturedPlane:
    """A flat rectangle with a texture.

    Attributes
    ----------
    texture : numpy.ndarray
        8-bit grey texture.
    ppm : float
        Texture pixels per metre.
    origin : numpy.ndarray
        Target-frame position of texture pixel (0, 0), metres.
    u, v : numpy.ndarray
        Unit vectors along the texture's x (columns) and y (rows), target frame.
    """

    texture: np.ndarray
    ppm: float
    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    _pyramid: list[np.ndarray] = field(default_factory=list, compare=False, repr=False)
    _coverage: dict[int, np.ndarray] = field(default_factory=dict, compare=False, repr=False)

    @property
    def normal(self) -> np.ndarray:
        """Unit normal, pointing away from the target camera (``+z`` side), target frame."""
        n = np.cross(self.u, self.v)
        return n if n[2] > 0 else -n

    def point(self, ij: np.ndarray) -> np.ndarray:
        """Target-frame points (N x 3, metres) of texture pixel coordinates (N x 2)."""
        ij = np.asarray(ij, dtype=float).reshape(-1, 2)
        return self.origin + (ij[:, :1] * self.u + ij[:, 1:2] * self.v) / self.ppm

    def corners(self) -> np.ndarray:
        """The plane's four corners (texture pixel-centre extremes), 4 x 3 metres."""
        h, w = self.texture.shape[:2]
        return self.point(np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]]))

    def level(self, n: int) -> np.ndarray:
        """Mip level ``n`` of the texture (level 0 is the texture), built on demand."""
        if not self._pyramid:
            self._pyramid.append(self.texture)
        while len(self._pyramid) <= n and min(self._pyramid[-1].shape[:2]) > 8:
            self._pyramid.append(cv2.pyrDown(self._pyramid[-1]))
        return self._pyramid[min(n, len(self._pyramid) - 1)]

    def clamp_level(self, n: int) -> int:
        """The finest level at most ``n`` that exists (the pyramid stops at 8 pixels)."""
        self.level(n)
        return min(n, len(self._pyramid) - 1)

    def coverage(self, n: int) -> np.ndarray:
        """An all-255 image of mip level ``n``'s size: warped, it is the plane's coverage."""
        if n not in self._coverage:
            self._coverage[n] = np.full(self.level(n).shape[:2], 255, np.uint8)
        return self._coverage[n]


def wall_plane(wall: Wall, texture: np.ndarray) -> TexturedPlane:
    """The wall as a textured plane, its texture stretched over ``width_m x height_m``."""
    h, w = texture.shape[:2]
    ppm = (w - 1) / wall.width_m
    u = wall.horizontal_axis
    v = np.array([0.0, 1.0, 0.0])
    origin = wall.centre - 0.5 * (w - 1) / ppm * u - 0.5 * (h - 1) / ppm * v
    return TexturedPlane(texture, ppm, origin, u, v)


@dataclass(frozen=True)
class Scene:
    """Textured planes in front of a plain background.

    Attributes
    ----------
    planes : tuple of TexturedPlane
        Drawn far to near (painter's order is decided per view).
    background : int
        Grey level of what lies beyond the planes.
    """

    planes: tuple[TexturedPlane, ...]
    background: int = 90


def load_texture(path: Path) -> np.ndarray:
    """A texture from an image file (grey)."""
    tex = read_image(path, grey=True)
    if min(tex.shape) < 32:
        raise InputError(f"texture {path} is too small ({tex.shape[1]}x{tex.shape[0]})")
    return tex


def add_rig(
    texture: np.ndarray,
    ppm: float,
    cols: int,
    rows: int,
    square_m: float,
    centre_px: tuple[float, float],
) -> np.ndarray:
    """A copy of ``texture`` with a checkerboard painted on it, centred at ``centre_px``.

    The board is drawn at exactly ``square_m`` per square (a sub-pixel affine warp of a sharp
    board), so a pose estimated from it is metric.
    """
    scale = square_m * ppm
    if scale < 4:
        raise InputError(f"rig squares of {square_m} m are under 4 texture pixels: enlarge them")
    S = 64
    board = checkerboard_texture(cols, rows, S)
    bh, bw = board.shape
    a = scale / S
    # board pixel-centre (x, y) -> texture a x + tx: the board's centre lands on centre_px
    tx = centre_px[0] - a * (bw - 1) / 2
    ty = centre_px[1] - a * (bh - 1) / 2
    if tx < 0 or ty < 0 or tx + a * bw > texture.shape[1] or ty + a * bh > texture.shape[0]:
        raise InputError("the rig does not fit on the wall at that position")
    A = np.array([[a, 0.0, tx], [0.0, a, ty]])
    size = (texture.shape[1], texture.shape[0])
    painted = cv2.warpAffine(board, A, size, flags=cv2.INTER_LINEAR)
    cover = cv2.warpAffine(np.full_like(board, 255), A, size, flags=cv2.INTER_LINEAR)
    alpha = cover.astype(np.float32) / 255.0
    out = texture.astype(np.float32) * (1 - alpha) + painted.astype(np.float32) * alpha
    return np.round(out).astype(np.uint8)
