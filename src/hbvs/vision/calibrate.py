"""Intrinsic calibration from views of a chessboard (OpenCV ``calibrateCamera``).

Views that repeat another view are dropped and counted: two views are the same when the RMS
distance between their detected inner corners is below :data:`DUPLICATE_TOL` of the image
diagonal (about 3 px at 640x480; a hand-held camera that moved at all moves the board more).
A calibration needs at least :data:`MIN_VIEWS` distinct views (10 to 20 from different angles
and distances are better), and reports how much of the image the boards covered: corners near
the edges are what pins the distortion down.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.errors import EstimationError, InputError
from hbvs.core.imageio import read_image

_SUBPIX = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 1e-4)

#: Fewest distinct views a calibration accepts.
MIN_VIEWS = 3
#: Most views a calibration reads.
MAX_VIEWS = 500
#: Two views are the same when their corners are this close (RMS), as a share of the diagonal.
DUPLICATE_TOL = 0.004
#: Side of the grid the board's coverage of the image is measured on, cells.
_COVERAGE_GRID = 200


@dataclass(frozen=True)
class CalibrationResult:
    """A calibration and how well it fits.

    Attributes
    ----------
    camera : Camera
        The estimated intrinsics and distortion.
    rms_px : float
        RMS reprojection error over all corners, pixels.
    per_view_px : dict[str, float]
        RMS reprojection error of each view used, pixels.
    not_found : list[str]
        Views in which the board was not found (left out).
    duplicates : list[tuple[str, str]]
        Views dropped because they repeat an earlier one: ``(dropped view, the view it
        repeats)``.
    coverage : float
        Share of the image (0 to 1) covered by the board in at least one view used.
    """

    camera: Camera
    rms_px: float
    per_view_px: dict[str, float]
    not_found: list[str]
    duplicates: list[tuple[str, str]] = field(default_factory=list)
    coverage: float = 0.0


def board_points(pattern: tuple[int, int], square_m: float) -> np.ndarray:
    """3-D inner-corner coordinates of a chessboard in its own plane (z = 0), metres, N x 3."""
    cols, rows = pattern
    grid = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2)
    return np.column_stack([grid * square_m, np.zeros(len(grid))]).astype(np.float32)


def find_board(grey: np.ndarray, pattern: tuple[int, int]) -> np.ndarray | None:
    """Sub-pixel inner corners of a chessboard (N x 2, row by row), or ``None`` if not found."""
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(grey, pattern, flags=flags)
    if not found:
        return None
    corners = cv2.cornerSubPix(grey, corners, (11, 11), (-1, -1), _SUBPIX)
    return corners.reshape(-1, 2)


def corner_distance(a: np.ndarray, b: np.ndarray) -> float:
    """RMS distance (pixels) between two detections of a board's corners (N x 2 each),
    in the order found or reversed (a symmetric board may be found either way round).
    """
    direct = float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))
    flipped = float(np.sqrt(np.mean(np.sum((a - b[::-1]) ** 2, axis=1))))
    return min(direct, flipped)


def board_coverage(corner_sets: Sequence[np.ndarray], size: tuple[int, int]) -> float:
    """Share of the image (0 to 1) inside the outline of the board in at least one view.

    Parameters
    ----------
    corner_sets : sequence of numpy.ndarray
        Inner corners of each view, N x 2 pixels.
    size : tuple of int
        Image ``(width, height)``, pixels.
    """
    width, height = size
    scale = _COVERAGE_GRID / max(width, height)
    grid = np.zeros((max(1, round(height * scale)), max(1, round(width * scale))), np.uint8)
    for corners in corner_sets:
        hull = cv2.convexHull((corners * scale).astype(np.float32)).astype(np.int32)
        cv2.fillConvexPoly(grid, hull, 1)
    return float(grid.mean())


def _find_views(
    images: Sequence[Path], pattern: tuple[int, int]
) -> tuple[dict[str, np.ndarray], list[str], list[tuple[str, str]], tuple[int, int]]:
    """The distinct views' corners by name, the views without the board, the repeats, the size."""
    kept: dict[str, np.ndarray] = {}
    not_found: list[str] = []
    duplicates: list[tuple[str, str]] = []
    size: tuple[int, int] | None = None
    for path in images:
        grey = read_image(path, grey=True)
        this = (grey.shape[1], grey.shape[0])
        if size is None:
            size = this
        elif this != size:
            raise InputError(
                f"{path} is {this[0]}x{this[1]}, the first view {size[0]}x{size[1]}: a "
                "calibration holds for one image size; give views taken at the size hbvs "
                "will run at"
            )
        corners = find_board(grey, pattern)
        if corners is None:
            not_found.append(str(path))
            continue
        tol = DUPLICATE_TOL * float(np.hypot(*size))
        same = next((n for n, c in kept.items() if corner_distance(corners, c) < tol), None)
        if same is not None:
            duplicates.append((str(path), same))
            continue
        kept[str(path)] = corners
    assert size is not None
    return kept, not_found, duplicates, size


def calibrate(
    images: Sequence[Path],
    pattern: tuple[int, int],
    square_m: float,
    fix_aspect: bool = False,
) -> CalibrationResult:
    """Calibrate a camera from chessboard views.

    Parameters
    ----------
    images : sequence of pathlib.Path
        Views of the board, all of one size (at most :data:`MAX_VIEWS`).
    pattern : tuple of int
        Inner corners per row and per column, e.g. ``(9, 6)``.
    square_m : float
        Side of a square, metres.
    fix_aspect : bool
        Keep ``fx / fy`` at 1 (OpenCV's ``CALIB_FIX_ASPECT_RATIO``).

    Raises
    ------
    InputError
        No views or too many, a file is unreadable, or the views differ in size.
    EstimationError
        The board was found in fewer than :data:`MIN_VIEWS` distinct views.
    """
    if not square_m > 0 or not np.isfinite(square_m):
        raise InputError(f"square size must be positive and finite, got {square_m}")
    if not 0 < len(images) <= MAX_VIEWS:
        raise InputError(f"give 1 to {MAX_VIEWS} views of the board, got {len(images)}")
    kept, not_found, duplicates, size = _find_views(images, pattern)
    found = len(kept) + len(duplicates)
    if len(kept) < MIN_VIEWS:
        repeats = (
            f", and only {len(kept)} of them distinct ({len(duplicates)} repeat another view)"
            if duplicates
            else ""
        )
        raise EstimationError(
            f"the {pattern[0]}x{pattern[1]} board was found in {found} of {len(images)} "
            f"views{repeats}; at least {MIN_VIEWS} distinct views are needed: check --board "
            "(inner corners) and take views from other positions and angles"
        )
    obj = board_points(pattern, square_m)
    names = list(kept)
    obj_pts = [obj] * len(names)
    img_pts = [kept[n].astype(np.float32).reshape(-1, 1, 2) for n in names]
    flags = cv2.CALIB_FIX_ASPECT_RATIO if fix_aspect else 0
    K0 = np.eye(3) if fix_aspect else None
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj_pts, img_pts, size, K0, None, flags=flags)
    per_view = {}
    for name, o, i, r, t in zip(names, obj_pts, img_pts, rvecs, tvecs, strict=True):
        proj, _ = cv2.projectPoints(o, r, t, K, dist)
        per_view[name] = float(np.sqrt(np.mean(np.sum((proj - i) ** 2, axis=2))))
    try:
        camera = Camera(size[0], size[1], K, dist.ravel())
    except ValueError as exc:
        raise EstimationError(f"the calibration is not usable ({exc}): take more views") from None
    coverage = board_coverage(list(kept.values()), size)
    return CalibrationResult(camera, float(rms), per_view, not_found, duplicates, coverage)
