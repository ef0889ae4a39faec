"""Pictures of an estimate: matches, inliers, and the target's outline in the current image."""

from __future__ import annotations

import cv2
import numpy as np

from hbvs.vision.features import Matches


def _bgr(image: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()


def draw_estimate(
    target: np.ndarray,
    current: np.ndarray,
    matches: Matches | None,
    inliers: np.ndarray | None,
    H: np.ndarray | None,
    outline: np.ndarray,
    max_lines: int = 300,
) -> np.ndarray:
    """Target (left) and current (right) side by side.

    Inlier matches are green lines, outliers thin red ones (at most ``max_lines`` of each, evenly
    chosen); with ``H``, the target image's outline mapped into the current image is drawn in
    blue.

    Parameters
    ----------
    target, current : numpy.ndarray
        The two images (grey or BGR), same height expected (the shorter is padded).
    matches : Matches or None
        Correspondences, pixels.
    inliers : numpy.ndarray or None
        Boolean mask over the matches.
    H : numpy.ndarray or None
        ``H_cur_from_target`` in pixels.
    outline : numpy.ndarray
        Polygon in the target image, N x 2 pixels (usually its corners).
    """
    a, b = _bgr(target), _bgr(current)
    h = max(a.shape[0], b.shape[0])
    a = cv2.copyMakeBorder(a, 0, h - a.shape[0], 0, 0, cv2.BORDER_CONSTANT)
    b = cv2.copyMakeBorder(b, 0, h - b.shape[0], 0, 0, cv2.BORDER_CONSTANT)
    canvas = np.hstack([a, b])
    off = np.array([a.shape[1], 0.0])
    if matches is not None and len(matches):
        mask = np.zeros(len(matches), bool) if inliers is None else inliers
        for sel, colour, width in ((~mask, (0, 0, 220), 1), (mask, (0, 200, 0), 1)):
            idx = np.flatnonzero(sel)
            if len(idx) > max_lines:
                idx = idx[np.linspace(0, len(idx) - 1, max_lines).astype(int)]
            for i in idx:
                p = tuple(np.round(matches.target[i]).astype(int))
                q = tuple(np.round(matches.current[i] + off).astype(int))
                cv2.line(canvas, p, q, colour, width, cv2.LINE_AA)
                cv2.circle(canvas, p, 2, colour, -1, cv2.LINE_AA)
                cv2.circle(canvas, q, 2, colour, -1, cv2.LINE_AA)
    if H is not None:
        pts = cv2.perspectiveTransform(outline.reshape(-1, 1, 2).astype(np.float64), H).reshape(
            -1, 2
        )
        pts = np.clip(pts + off, -10 * canvas.shape[1], 10 * canvas.shape[1])
        cv2.polylines(canvas, [np.round(pts).astype(np.int32)], True, (255, 120, 0), 2, cv2.LINE_AA)
    return canvas
