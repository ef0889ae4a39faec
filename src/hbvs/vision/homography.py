"""Homography fitting: normalised DLT (Hartley), with the checks a robust pipeline needs."""

from __future__ import annotations

import numpy as np

from hbvs.errors import EstimationError, GeometryError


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
    _, sv, vt = np.linalg.svd(A)
    sv = np.concatenate([sv, np.zeros(9 - len(sv))])  # 4 points give 8 rows: pad to 9
    if sv[-2] < 1e-10 * sv[0]:
        raise EstimationError("the correspondences do not determine a unique homography")
    Hn = vt[-1].reshape(3, 3)
    H = np.linalg.solve(Td, Hn @ Ts)
    H /= np.linalg.norm(H)
    return -H if H[2, 2] < 0 else H
