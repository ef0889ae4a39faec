"""The rectify-and-track pass that refines a robust homography, and the guard that judges it.

The current image is warped onto the target by ``H^-1``; there it differs from the target by a
homography close to the identity, patches look alike and Lucas-Kanade positions carry no
perspective bias (feature positions under strong perspective do). Shi-Tomasi corners of the
target are tracked into the warped image, a residual homography ``R`` is fitted to three
quarters of the tracks, and the last quarter, held out, judges it: ``H R`` replaces ``H`` only
when it lowers a robust residual (a truncated RMS) of the held-out tracks, which neither ``H``
(fitted to feature matches) nor ``R`` was fitted to, and lowers it by more than the tracks'
noise explains (a paired test over the held-out tracks, :data:`SIGNIFICANCE` standard errors).

Real cameras do not expose two views alike: a zoomed view is exposed, vignetted and focused
differently, and Lucas-Kanade, which compares grey levels as they are, is pulled by the
difference. When the two registered images are exposed differently (:func:`exposure_mismatch`
above :data:`EXPOSURE_TOLERANCE`), both are tracked after a local contrast normalisation
(:func:`normalise_contrast`: each pixel less its neighbourhood's mean, over its standard
deviation), which removes gain, offset and slow shading. The current image is normalised after
it is rectified, so that its neighbourhoods are the target's (normalised before, a zoomed view's
neighbourhoods are a zoom's worth smaller, and the tracks were worse than without it). Two
renderings of one simulated scene are tracked as they are, which is more precise there. On pairs
that model a zoom lens's optics (``tests/vision/optics.py``) the refinement without these two
changes was accepted on held-out gains of 1 to 4%, within the tracks' noise, and made the
estimate up to four times worse than the robust fit it started from. The paired test applies
to the first pass, which protects the robust fit; a further pass starts from a refinement the
tracks confirmed, and its gains lie below their noise (the tracks, measured again after a better
rectification, are themselves better).

Only the part of the warped image that comes from inside the current image is real (the rest is
black). A corner is tracked only when its whole Lucas-Kanade window lies in that part, measured in
target pixels: when the current view is zoomed in, a margin counted in current pixels shrinks by
the zoom in the target, windows straddle the black border and their tracks are pulled towards it.
When the current image sees less than half of the target, the corners are chosen afresh inside
the part it sees, as densely as the whole target's corners are spread over the whole image.

The tracking front end (:mod:`hbvs.vision.tracking`) registers its frames to the target with
these same passes (:func:`refine_passes`); on a camera at rest it asks for them without the guard
(``guard=False``), since there the input homography is the last frame's estimate, not one of
this frame to protect.
"""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np

from hbvs.core.geometry import transfer_points
from hbvs.vision.guard import MIN_HELD_OUT, SIGNIFICANCE, Refinement, judge_tracks
from hbvs.vision.homography import degeneracy
from hbvs.vision.photometry import EXPOSURE_TOLERANCE, exposure_mismatch, normalise_contrast

#: Tracked target corners must land this far inside the current image, pixels.
REFINE_MARGIN_PX = 15.0
#: Lucas-Kanade window (pixels) and pyramid levels above the image: the levels let a track
#: catch up the robust fit's error under strong perspective (up to 9 px on graffiti 1->3).
LK_WINDOW_PX = 17
LK_LEVELS = 2
#: Every corner's window, grown by this much (target pixels), must come from the current image.
WINDOW_MARGIN_PX = LK_WINDOW_PX // 2 + 2
#: A further pass runs only after a pass that cut the held-out residual below this fraction of
#: what it was: the start was then far from converged (a zoomed or turned view), and tracks
#: measured again after the better rectification are more accurate. Near convergence the tracks'
#: noise dominates and a further pass only redraws it.
REPEAT_BELOW = 0.5
#: Below this fraction of the target in view, corners are chosen afresh inside the visible part.
SPARSE_VIEW = 0.5
#: Shi-Tomasi settings: quality level, smallest spacing (pixels) over the whole target, block.
CORNER_QUALITY = 0.01
CORNER_SPACING_PX = 10.0
CORNER_BLOCK = 7

_LK_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01)


class TargetCorners:
    """Shi-Tomasi corners of the (undistorted, grey) target, chosen for each view.

    Parameters
    ----------
    grey : numpy.ndarray
        The target image, 8-bit grey, undistorted.
    mask : numpy.ndarray
        8-bit mask of the target: corners only where it is non-zero.
    """

    def __init__(self, grey: np.ndarray, mask: np.ndarray) -> None:
        self.grey = grey
        self.mask = mask
        h, w = grey.shape[:2]
        # about one corner per 770 pixels: 400 at 640x480, 100 at 320x240
        self.count = int(np.clip(w * h / 768, 100, 400))
        self._points: np.ndarray | None = None
        self._pool: np.ndarray | None = None
        self._normalised: np.ndarray | None = None

    @property
    def normalised(self) -> np.ndarray:
        """The grey target after :func:`normalise_contrast` (computed once)."""
        if self._normalised is None:
            self._normalised = normalise_contrast(self.grey)
        return self._normalised

    def _detect(self, count: int, spacing: float) -> np.ndarray:
        found = cv2.goodFeaturesToTrack(
            self.grey, count, CORNER_QUALITY, spacing, mask=self.mask, blockSize=CORNER_BLOCK
        )
        return found.reshape(-1, 2).astype(float) if found is not None else np.zeros((0, 2))

    @property
    def points(self) -> np.ndarray:
        """The corners spread over the whole target, N x 2 pixels, strongest first (found once)."""
        if self._points is None:
            self._points = self._detect(self.count, CORNER_SPACING_PX)
        return self._points

    def _dense(self, keep: np.ndarray, spacing: float) -> np.ndarray:
        """The strongest pool corner of each ``spacing``-sized cell among those ``keep`` selects."""
        pts = self._pool[keep]
        cells = np.floor(pts / spacing).astype(np.int64)
        key = cells[:, 0] * (1 << 20) + cells[:, 1]
        _, first = np.unique(key, return_index=True)  # the pool is sorted strongest first
        return pts[np.sort(first)][: self.count]

    def select(self, H: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """Corners whose Lucas-Kanade window the current image of ``H`` shows in full.

        Parameters
        ----------
        H : numpy.ndarray
            ``H_cur_from_target`` (pixels).
        size : tuple of int
            ``(width, height)`` of the current image.
        """
        fraction = visible_fraction(H, size, self.grey.shape[1::-1])
        if fraction >= SPARSE_VIEW:
            return self.points[trackable(self.points, H, size)]
        if self._pool is None:
            self._pool = self._detect(0, 3.0)  # every corner, at least 3 pixels apart
        keep = trackable(self._pool, H, size)
        spacing = max(3.0, CORNER_SPACING_PX * math.sqrt(fraction))
        return self._dense(keep, spacing)


def _homogeneous(H: np.ndarray, points: np.ndarray) -> np.ndarray:
    return np.column_stack([points, np.ones(len(points))]) @ H.T


def visible_fraction(H: np.ndarray, size: tuple[int, int], target_size: tuple[int, int]) -> float:
    """Fraction of the target image's area that the current image of ``H`` shows (0 to 1).

    1 when part of the current image sees beyond the plane's horizon (the outline is then not
    a quadrilateral; the corner checks decide alone).
    """
    w, h = size
    rect = np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], float)
    q = _homogeneous(np.linalg.inv(H), rect)
    if np.any(q[:, 2] <= 0):
        return 1.0
    outline = (q[:, :2] / q[:, 2:]).astype(np.float32)
    tw, th = target_size
    target = np.array([[0, 0], [tw - 1, 0], [tw - 1, th - 1], [0, th - 1]], np.float32)
    area, _ = cv2.intersectConvexConvex(outline, target)
    return float(np.clip(area / ((tw - 1) * (th - 1)), 0.0, 1.0))


def trackable(points: np.ndarray, H: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Which target corners (N x 2) can be tracked in the current image of ``H``.

    A corner must land :data:`REFINE_MARGIN_PX` inside the current image (an open interval), and
    the four corners of its window grown by :data:`WINDOW_MARGIN_PX` (target pixels) must land
    inside it and in front of the camera.
    """
    w, h = size
    if len(points) == 0:
        return np.zeros(0, bool)
    seen = transfer_points(H, points)
    m = REFINE_MARGIN_PX
    ok = (seen[:, 0] > m) & (seen[:, 0] < w - m) & (seen[:, 1] > m) & (seen[:, 1] < h - m)
    r = WINDOW_MARGIN_PX
    for dx, dy in ((-r, -r), (r, -r), (r, r), (-r, r)):
        q = _homogeneous(H, points + np.array([dx, dy], float))
        front = q[:, 2] > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            u, v = q[:, 0] / q[:, 2], q[:, 1] / q[:, 2]
        ok &= front & (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)
    return ok


def track(target: np.ndarray, warped: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, ...]:
    """Lucas-Kanade tracks of target ``points`` into the rectified image: ``(src, dst)``."""
    p0 = points.astype(np.float32).reshape(-1, 1, 2)
    lk = {"winSize": (LK_WINDOW_PX, LK_WINDOW_PX), "maxLevel": LK_LEVELS, "criteria": _LK_CRITERIA}
    p1, status, _ = cv2.calcOpticalFlowPyrLK(target, warped, p0, None, **lk)
    ok = status.ravel() == 1
    return p0.reshape(-1, 2)[ok].astype(float), p1.reshape(-1, 2)[ok].astype(float)


def refine_homography(
    corners: TargetCorners,
    current: np.ndarray,
    H: np.ndarray,
    min_inliers: int,
    *,
    guard: bool = True,
    strict: bool = True,
    significance: float | None = None,
) -> Refinement:
    """One guarded rectify-and-track pass (see the module's description).

    Parameters
    ----------
    corners : TargetCorners
        The target's corners (and the grey target).
    current : numpy.ndarray
        The current image, 8-bit grey, undistorted.
    H : numpy.ndarray
        ``H_cur_from_target`` to refine (pixels).
    min_inliers : int
        Fewest inlier tracks the residual homography needs.
    guard : bool
        Judge the refinement on held-out tracks (see :func:`judge_tracks`).
    strict : bool
        Track the contrast-normalised images (:func:`normalise_contrast`) and keep the refined
        homography only when the held-out tracks favour it by :data:`SIGNIFICANCE` standard
        errors: what a single image against the target needs, where ``H`` is a robust fit to
        protect. ``False``: track the grey images as they are and keep any gain (the tracking
        front end, registering frames whose exposure its target shares, as before).
    significance : float, optional
        Standard errors by which the held-out tracks must favour the refinement; by default
        :data:`SIGNIFICANCE` when ``strict``, else 0.

    Returns
    -------
    Refinement
        The homography to use (``H`` itself unless the held-out tracks favour the refined one,
        or it is degenerate) and the evidence, the tracks included.
    """
    h, w = current.shape[:2]
    pts = corners.select(H, (w, h))
    if len(pts) < min_inliers + (MIN_HELD_OUT if guard else 0):
        return Refinement(H, False, f"too few corners in view: {len(pts)}")
    back = np.linalg.inv(H)
    warped = cv2.warpPerspective(current, back, (w, h), flags=cv2.INTER_LINEAR)
    target = corners.grey
    if strict:
        inside = cv2.warpPerspective(
            np.ones((h, w), np.float32), back, (w, h), flags=cv2.INTER_LINEAR
        )
        inside = (inside > 0.999).astype(np.float32)
        if exposure_mismatch(corners.grey, warped, inside) > EXPOSURE_TOLERANCE:
            # normalised in the target's frame, so that both images share the neighbourhoods
            exact = cv2.warpPerspective(
                current.astype(np.float32), back, (w, h), flags=cv2.INTER_LINEAR
            )
            target, warped = corners.normalised, normalise_contrast(exact, inside)
    src, dst = track(target, warped, pts)
    if significance is None:
        significance = SIGNIFICANCE if strict else 0.0
    R, verdict = judge_tracks(src, dst, min_inliers, guard=guard, significance=significance)
    verdict = replace(verdict, target_points=src, current_points=transfer_points(H, dst))
    if R is None:
        return replace(verdict, H=H)
    refined = H @ R
    refined = refined / refined[2, 2]
    if reason := degeneracy(refined, src, (w, h)):
        return replace(verdict, H=H, accepted=False, reason=reason)
    return replace(verdict, H=refined)


def refine_passes(
    corners: TargetCorners,
    current: np.ndarray,
    H: np.ndarray,
    min_inliers: int,
    passes: int,
    *,
    guard: bool = True,
    strict: bool = True,
) -> tuple[Refinement, ...]:
    """Up to ``passes`` passes of :func:`refine_homography`, each from the last one's result.

    A further pass runs only while the last one was still converging (:func:`converging`); the
    last pass's ``H`` is the homography to use. ``guard`` and ``strict`` as there.
    """
    done: list[Refinement] = []
    while len(done) < passes and (not done or converging(done[-1])):
        # only the first pass protects the robust fit; a further one starts from a refinement
        # the tracks confirmed, and gains there lie below the tracks' noise (re-tracked after a
        # better rectification, the tracks themselves are better)
        significance = None if not done else 0.0
        done.append(
            refine_homography(
                corners,
                current,
                H,
                min_inliers,
                guard=guard,
                strict=strict,
                significance=significance,
            )
        )
        H = done[-1].H
    return tuple(done)


def converging(last: Refinement) -> bool:
    """Whether a further pass may help.

    The last pass was kept and cut the held-out residual below :data:`REPEAT_BELOW` of what it
    was.
    """
    return last.accepted and last.residual_after_px < REPEAT_BELOW * last.residual_before_px
