"""Homography fitting: normalised DLT (Hartley), with the checks a robust pipeline needs."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
from pydantic import Field

from hbvs.core.errors import EstimationError, GeometryError
from hbvs.core.geometry import transfer_points
from hbvs.core.params import Params


def check_points(points: np.ndarray, name: str = "points") -> np.ndarray:
    """Return ``points`` as a finite float N x 2 array or raise :class:`GeometryError`."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise GeometryError(f"{name} must be an N x 2 array, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise GeometryError(f"{name} has non-finite coordinates")
    return pts


def hartley_normalisation(points: np.ndarray) -> np.ndarray:
    """Similarity ``T`` moving the centroid to 0 and the mean distance from it to sqrt(2)."""
    centroid = points.mean(axis=0)
    mean_dist = np.mean(np.linalg.norm(points - centroid, axis=1))
    if mean_dist <= 0.0:
        raise EstimationError("all points coincide: no homography can be fitted")
    s = np.sqrt(2.0) / mean_dist
    return np.array([[s, 0.0, -s * centroid[0]], [0.0, s, -s * centroid[1]], [0.0, 0.0, 1.0]])


def _max_collinear_residual(points: np.ndarray) -> float:
    """Smallest singular value of the centred points relative to the largest (0 if collinear)."""
    sv = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    return float(sv[-1] / sv[0]) if sv[0] > 0 else 0.0


def fit_homography_dlt(src: np.ndarray, dst: np.ndarray, *, min_spread: float = 1e-6) -> np.ndarray:
    """Homography ``H`` with ``dst ~ H src`` by the normalised direct linear transform.

    Points are normalised (Hartley), each correspondence gives two rows of ``A h = 0``, and ``h``
    is the right singular vector of the smallest singular value; the result is de-normalised.

    Parameters
    ----------
    src, dst : numpy.ndarray
        Corresponding points, N x 2 pixels, ``N >= 4``.
    min_spread : float
        Smallest accepted ratio of the point sets' singular values: below it the points are
        (nearly) collinear and do not determine a homography.

    Returns
    -------
    numpy.ndarray
        ``H`` (3, 3), scaled so that its Frobenius norm is 1 and ``H[2, 2] >= 0``.

    Raises
    ------
    EstimationError
        Fewer than 4 correspondences, collinear points, or a rank-deficient system.
    """
    src = check_points(src, "src")
    dst = check_points(dst, "dst")
    if src.shape != dst.shape:
        raise GeometryError(f"src and dst differ in shape: {src.shape} vs {dst.shape}")
    n = len(src)
    if n < 4:
        raise EstimationError(f"a homography needs at least 4 correspondences, got {n}")
    for pts, name in ((src, "source"), (dst, "destination")):
        if _max_collinear_residual(pts) < min_spread:
            raise EstimationError(f"the {name} points are collinear: no homography is defined")
    Ts, Td = hartley_normalisation(src), hartley_normalisation(dst)
    s = src @ Ts[:2, :2].T + Ts[:2, 2]
    d = dst @ Td[:2, :2].T + Td[:2, 2]
    zeros, ones = np.zeros(n), np.ones(n)
    x, y, u, v = s[:, 0], s[:, 1], d[:, 0], d[:, 1]
    A = np.empty((2 * n, 9))
    A[0::2] = np.column_stack([-x, -y, -ones, zeros, zeros, zeros, u * x, u * y, u])
    A[1::2] = np.column_stack([zeros, zeros, zeros, -x, -y, -ones, v * x, v * y, v])
    # thin SVD (no 2N x 2N U); 4 points give 8 rows, where the full V is needed
    _, sv, vt = np.linalg.svd(A, full_matrices=len(A) < 9)
    sv = np.concatenate([sv, np.zeros(9 - len(sv))])  # 4 points give 8 rows: pad to 9
    if sv[-2] < 1e-10 * sv[0]:
        raise EstimationError("the correspondences do not determine a unique homography")
    Hn = vt[-1].reshape(3, 3)
    H = np.linalg.solve(Td, Hn @ Ts)
    H /= np.linalg.norm(H)
    return -H if H[2, 2] < 0 else H


class HomographyParams(Params):
    """Robust homography fitting."""

    method: Literal["magsac", "ransac"] = Field("magsac", description="OpenCV robust estimator")
    threshold_px: float = Field(3.0, gt=0, le=1000, description="inlier threshold, pixels")
    confidence: float = Field(0.999, gt=0, lt=1)
    max_iterations: int = Field(5000, ge=10, le=1_000_000)
    min_inliers: int = Field(
        15, ge=4, le=100_000, description="fewer inliers than this: no estimate"
    )
    min_inlier_ratio: float = Field(0.1, ge=0, le=1, description="smallest inliers / matches")


@dataclass(frozen=True)
class HomographyFit:
    """A robust homography and its quality.

    Attributes
    ----------
    H : numpy.ndarray
        Pixel homography ``H_cur_from_target`` with ``H[2, 2] = 1``.
    inliers : numpy.ndarray
        Boolean mask over the matches.
    matches : int
        Number of matches the fit was given.
    rms_px : float
        RMS transfer error of the inliers (target -> current), pixels.
    """

    H: np.ndarray
    inliers: np.ndarray
    matches: int
    rms_px: float

    @property
    def n_inliers(self) -> int:
        """Number of inliers."""
        return int(self.inliers.sum())

    @property
    def inlier_ratio(self) -> float:
        """Inliers over matches."""
        return self.n_inliers / self.matches if self.matches else 0.0


def transfer_errors(H: np.ndarray, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Distance (pixels) between ``H src`` and ``dst`` for each correspondence."""
    return np.linalg.norm(transfer_points(H, src) - dst, axis=1)


def degeneracy(H: np.ndarray, points: np.ndarray, size: tuple[int, int]) -> str:
    """Why ``H`` is unusable for points of an image of ``size = (w, h)``, or ``""``.

    Checks: finite entries; not near-singular (after scaling pixels by the image size); and
    orientation kept: the local Jacobian ``det(H) / w^3`` is positive at every given point (a
    plane seen from two cameras in front of it is never mirrored).
    """
    if not np.all(np.isfinite(H)):
        return "the homography has non-finite entries"
    s = 1.0 / max(size)
    S = np.diag([s, s, 1.0])
    sv = np.linalg.svd(S @ H @ np.linalg.inv(S), compute_uv=False)
    if sv[-1] < 1e-6 * sv[0]:
        return "the homography is nearly singular"
    w = np.column_stack([points, np.ones(len(points))]) @ H[2]
    jac = np.linalg.det(H) / w**3
    if np.any(jac <= 0):
        return "the homography reverses orientation (a mirror image or a point behind a camera)"
    return ""


def fit_homography_robust(
    target: np.ndarray, current: np.ndarray, params: HomographyParams, size: tuple[int, int]
) -> HomographyFit:
    """Robust ``H_cur_from_target``: OpenCV's MAGSAC++ (or RANSAC), then our DLT on the inliers.

    Parameters
    ----------
    target, current : numpy.ndarray
        Matched points, N x 2 pixels.
    params : HomographyParams
        Estimator, threshold and acceptance limits.
    size : tuple of int
        ``(width, height)`` of the images, for the degeneracy checks.

    Raises
    ------
    EstimationError
        Too few matches or inliers, or a degenerate homography; the message says which.
    """
    target = check_points(target, "target points")
    current = check_points(current, "current points")
    n = len(target)
    if n < params.min_inliers:
        raise EstimationError(
            f"too few matches: {n}, need at least {params.min_inliers} "
            "(is the target in view, and textured?)"
        )
    method = cv2.USAC_MAGSAC if params.method == "magsac" else cv2.RANSAC
    H0, mask = cv2.findHomography(
        target,
        current,
        method,
        params.threshold_px,
        maxIters=params.max_iterations,
        confidence=params.confidence,
    )
    if H0 is None or mask is None:
        raise EstimationError(f"no homography fits the {n} matches")
    inliers = mask.ravel().astype(bool)
    k = int(inliers.sum())
    if k < params.min_inliers or k < params.min_inlier_ratio * n:
        raise EstimationError(
            f"too few inliers: {k} of {n} matches (need {params.min_inliers} and "
            f"{params.min_inlier_ratio:.0%}); the images may show different scenes"
        )
    H = fit_homography_dlt(target[inliers], current[inliers])
    H = H / H[2, 2]
    if reason := degeneracy(H, target[inliers], size):
        raise EstimationError(reason)
    rms = float(np.sqrt(np.mean(transfer_errors(H, target[inliers], current[inliers]) ** 2)))
    return HomographyFit(H, inliers, n, rms)
