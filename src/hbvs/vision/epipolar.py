"""Fundamental matrix (normalised 8-point, robust) and its epipoles; planar-scene detection."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from pydantic import Field

from hbvs.core.errors import EstimationError
from hbvs.core.params import Params
from hbvs.vision.homography import check_points, hartley_normalisation, transfer_errors


class FundamentalParams(Params):
    """Robust fundamental-matrix fitting and the planarity test."""

    threshold_px: float = Field(
        1.5, gt=0, le=1000, description="epipolar distance of an inlier, pixels"
    )
    confidence: float = Field(0.999, gt=0, lt=1)
    max_iterations: int = Field(5000, ge=10, le=1_000_000)
    min_parallax_px: float = Field(
        8.0,
        gt=0,
        le=10_000,
        description="distance from the plane's homography that counts as off-plane",
    )
    min_off_plane: int = Field(
        12, ge=8, le=100_000, description="off-plane inliers needed for a valid F"
    )
    min_off_plane_ratio: float = Field(
        0.05, ge=0, le=1, description="off-plane share of the inliers needed for a valid F"
    )


def fit_fundamental_8point(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Normalised 8-point fundamental matrix with ``x_cur^T F x_target = 0``, rank 2, norm 1.

    Raises
    ------
    EstimationError
        Fewer than 8 correspondences.
    """
    target = check_points(target, "target points")
    current = check_points(current, "current points")
    n = len(target)
    if n < 8:
        raise EstimationError(f"a fundamental matrix needs at least 8 correspondences, got {n}")
    Tt, Tc = hartley_normalisation(target), hartley_normalisation(current)
    a = target @ Tt[:2, :2].T + Tt[:2, 2]
    b = current @ Tc[:2, :2].T + Tc[:2, 2]
    A = np.column_stack(
        [
            b[:, 0] * a[:, 0],
            b[:, 0] * a[:, 1],
            b[:, 0],
            b[:, 1] * a[:, 0],
            b[:, 1] * a[:, 1],
            b[:, 1],
            a[:, 0],
            a[:, 1],
            np.ones(n),
        ]
    )
    Fn = np.linalg.svd(A, full_matrices=False)[2][-1].reshape(3, 3)
    u, s, vt = np.linalg.svd(Fn)
    Fn = u @ np.diag([s[0], s[1], 0.0]) @ vt
    F = Tc.T @ Fn @ Tt
    return F / np.linalg.norm(F)


def _null_point(M: np.ndarray) -> np.ndarray:
    """Right null vector of a rank-2 matrix as a pixel point (``inf`` where at infinity)."""
    e = np.linalg.svd(M)[2][-1]
    if abs(e[2]) < 1e-12 * np.abs(e).max():
        return np.array(
            [
                math.copysign(math.inf, e[0]) if e[0] else 0.0,
                math.copysign(math.inf, e[1]) if e[1] else 0.0,
            ]
        )
    return e[:2] / e[2]


def epipoles_from_fundamental(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(e_C, e_T)`` in pixels: ``F^T e_C = 0`` (current image), ``F e_T = 0`` (target image)."""
    return _null_point(F.T), _null_point(F)


@dataclass(frozen=True)
class FundamentalFit:
    """A fundamental matrix and its support.

    Attributes
    ----------
    F : numpy.ndarray
        ``x_cur^T F x_target = 0``, Frobenius norm 1.
    inliers : numpy.ndarray
        Boolean mask over the matches.
    off_plane : int
        Inliers that the homography does not explain (what actually constrains ``F``).
    """

    F: np.ndarray
    inliers: np.ndarray
    off_plane: int


def fit_fundamental_robust(
    target: np.ndarray,
    current: np.ndarray,
    params: FundamentalParams,
    H: np.ndarray | None = None,
) -> FundamentalFit:
    """Robust ``F`` (MAGSAC++), refitted with the normalised 8-point method on the inliers.

    With ``H`` (the scene plane's homography) the inliers that it explains within
    ``params.min_parallax_px`` are set aside: a plane alone does not determine ``F`` (any ``F``
    compatible with ``H`` fits it), so too few off-plane inliers make ``F`` meaningless and
    raise :class:`EstimationError` instead of returning arbitrary epipoles.
    """
    target = check_points(target, "target points")
    current = check_points(current, "current points")
    if len(target) < 8:
        raise EstimationError(f"too few matches for a fundamental matrix: {len(target)}")
    F0, mask = cv2.findFundamentalMat(
        target,
        current,
        cv2.USAC_MAGSAC,
        params.threshold_px,
        params.confidence,
        params.max_iterations,
    )
    if F0 is None or mask is None or F0.shape != (3, 3):
        raise EstimationError("no fundamental matrix fits the matches")
    inliers = mask.ravel().astype(bool)
    off = inliers.copy()
    if H is not None:
        off &= transfer_errors(H, target, current) > params.min_parallax_px
    n_off = int(off.sum())
    if n_off < params.min_off_plane or n_off < params.min_off_plane_ratio * inliers.sum():
        raise EstimationError(
            f"the matches lie on one plane ({inliers.sum() - n_off} of {inliers.sum()} "
            "inliers fit the homography): the fundamental matrix, and so its epipoles, "
            "is undefined; use the homography or rig epipole source"
        )
    F = fit_fundamental_8point(target[inliers], current[inliers])
    return FundamentalFit(F, inliers, n_off)
