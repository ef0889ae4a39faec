"""A tracking front end: features followed from frame to frame, checked against the target.

On an anchor frame the full front end (SIFT matching against the target, robust fit, the
rectify-and-track pass) gives ``H``; the target's corners (Shi-Tomasi, found once) are placed in
the current image through it. On the frames in between, those points are tracked from the
previous image with pyramidal Lucas-Kanade, started where the last two frames' motion predicts
them, and the homography is fitted directly from their target positions to their tracked
positions, so it always maps the target to the current image: nothing is multiplied along the
way. Tracks the fit does not explain (farther than ``max_residual_px``) are dropped; a
forward-backward check can be asked for too (``backward_check``).

The tracked homography is checked and refined against the target itself, and the points placed
afresh through the result, whenever it is in doubt: every ``reanchor_every`` frames (drift),
when too few points survive (the view moved on), when too few tracks agree or they agree badly
(the motion outran the tracker), and while the camera is at rest. The check is the full front
end's own refinement (:func:`hbvs.vision.refine.refine_passes`, as many passes as
``refine_passes`` asks, at least one): the frame warped onto the target, the target's corners
whose window the frame shows (judged in target pixels) tracked into it with the same
Lucas-Kanade settings, a residual homography kept only when the held-out tracks favour it and
it is not degenerate. The homography passes the check when the last pass's tracks agree with
the result as a tracked fit must (``min_inlier_ratio`` within the homography's
``threshold_px``, ``max_rms_px``).

At rest, frame-to-frame tracks would repeat the last frame's estimate, error and all, where a
robot that stands still to average its estimates needs independent ones: there the frame is
registered to the target directly, without tracking, in one pass without the held-out guard,
whose refusal would hand on the last frame's estimate (the only other candidate) unchanged. Full
matching (a new anchor) happens only when the check fails: the target's own corners do not
agree with the homography. A failed anchor gives an invalid measurement and forgets the tracks,
so a homography is never carried over frames that did not show the target.
"""

from __future__ import annotations

import math
import time

import cv2
import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.errors import EstimationError
from hbvs.core.geometry import transfer_distance, transfer_points
from hbvs.core.imageio import to_grey
from hbvs.core.measurement import Measurement
from hbvs.vision.estimator import Estimate, Estimator
from hbvs.vision.features import Matches
from hbvs.vision.homography import HomographyFit, fit_homography_robust, transfer_errors
from hbvs.vision.params import EstimatorParams, TrackingParams
from hbvs.vision.refine import TargetCorners, refine_passes

#: Lucas-Kanade stopping rule of the frame-to-frame tracks (the registration to the target uses
#: :func:`hbvs.vision.refine.track`'s).
_LK = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03)
#: Below this frame-to-frame motion (mean corner displacement, pixels) the camera is at rest.
REST_PX = 0.25
#: A larger frame-to-frame motion (pixels) is a jump, not a motion to extrapolate.
MAX_PREDICTED_PX = 120.0


def motion_px(H: np.ndarray, H_before: np.ndarray | None, corners: np.ndarray) -> float:
    """How far the image moved between two homographies: mean corner displacement, pixels."""
    return math.inf if H_before is None else transfer_distance(H, H_before, corners)


def predict(H: np.ndarray, H_before: np.ndarray | None, corners: np.ndarray) -> np.ndarray:
    """The next frame's homography if the last frame-to-frame motion repeats.

    No motion is predicted after a jump (more than :data:`MAX_PREDICTED_PX`): that is a
    re-anchor after a cut, not a motion that goes on.
    """
    if H_before is None or motion_px(H, H_before, corners) > MAX_PREDICTED_PX:
        return H
    P = H @ np.linalg.inv(H_before) @ H
    return P / P[2, 2] if np.all(np.isfinite(P)) and abs(P[2, 2]) > 1e-12 else H


class TrackingEstimator:
    """The tracking front end; the same interface as :class:`~hbvs.vision.estimator.Estimator`.

    Parameters
    ----------
    target_image : numpy.ndarray
        The target image.
    camera : Camera
        Intrinsics.
    params : EstimatorParams
        Settings of the full front end used on anchor frames (and the interpretation).
    tracking : TrackingParams
        Tracking settings.

    Attributes
    ----------
    anchors : int
        Frames matched in full (SIFT against the target), failed ones included.
    checks : int
        Frames whose homography was checked and refined against the target.
    """

    def __init__(
        self,
        target_image: np.ndarray,
        camera: Camera,
        params: EstimatorParams,
        tracking: TrackingParams | None = None,
    ) -> None:
        self.full = Estimator(target_image, camera, params, strict=False)
        self.camera = camera
        self.params = params
        self.tracking = tracking or params.tracking
        self.target_image = target_image
        self._corners = camera.corners()
        self._target = TargetCorners(
            to_grey(self.full.undistort_image(target_image)), self.full.target_mask
        )
        self._prev: np.ndarray | None = None  # the previous image, grey; None: lost
        self._target_pts = np.zeros((0, 2))  # N x 2, target image
        self._current_pts = np.zeros((0, 2))  # N x 2, previous image
        self._H: np.ndarray | None = None  # the previous image's homography
        self._H_before: np.ndarray | None = None  # the one before it (for the prediction)
        self._placed = 0
        self._since_check = 0
        self._resting = False
        self.anchors = 0
        self.checks = 0

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` of the images."""
        return self.camera.width, self.camera.height

    @property
    def tracking_target(self) -> bool:
        """Whether the next frame is tracked (else it is matched in full)."""
        return self._prev is not None

    def measure(self, image: np.ndarray, t: float) -> Measurement:
        """The measurement of one image."""
        return self.estimate(image, t).measurement

    def lose(self) -> None:
        """Forget the tracks: the next frame is matched in full."""
        self._prev = self._H = self._H_before = None
        self._target_pts = self._current_pts = np.zeros((0, 2))
        self._resting = False

    def _place(self, H: np.ndarray, grey: np.ndarray) -> None:
        """Put the target's corners into the current image through ``H``."""
        pts = self._target.points
        seen = transfer_points(H, pts)
        ok = self.camera.contains(seen, self.tracking.window_px)
        self._target_pts, self._current_pts = pts[ok], seen[ok]
        self._placed = int(ok.sum())
        self._since_check = 0
        self._H_before, self._H = self._H, H
        self._prev = grey

    def _anchor(self, image: np.ndarray, grey: np.ndarray, t: float) -> Estimate:
        est = self.full.estimate(image, t)
        self.anchors += 1
        self._resting = False
        if not est.measurement.valid or est.H_pixels is None:
            self.lose()
            return est
        self._place(est.H_pixels, grey)
        return est

    def _track(self, grey: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Track the points into ``grey``: their target positions and their new positions."""
        tp = self.tracking
        p0 = self._current_pts.astype(np.float32).reshape(-1, 1, 2)
        H_next = predict(self._H, self._H_before, self._corners)
        p1 = transfer_points(H_next, self._target_pts).astype(np.float32).reshape(-1, 1, 2)
        lk = {"winSize": (tp.window_px, tp.window_px), "maxLevel": tp.levels, "criteria": _LK}
        flags = cv2.OPTFLOW_USE_INITIAL_FLOW
        p1, st, _ = cv2.calcOpticalFlowPyrLK(self._prev, grey, p0, p1, flags=flags, **lk)
        keep = st.ravel() == 1
        if tp.backward_check:
            pb, stb, _ = cv2.calcOpticalFlowPyrLK(grey, self._prev, p1, None, **lk)
            keep &= stb.ravel() == 1
            keep &= np.linalg.norm((pb - p0).reshape(-1, 2), axis=1) < tp.fb_max_px
        return self._target_pts[keep], p1.reshape(-1, 2)[keep].astype(float)

    def _register(
        self, grey: np.ndarray, H: np.ndarray, *, guard: bool = True
    ) -> tuple[HomographyFit, Matches] | None:
        """The frame registered to the target from ``H``, or ``None`` when the two disagree.

        The refinement of the full front end from ``H`` (:func:`~hbvs.vision.refine.refine_passes`,
        ``guard`` as there); ``None`` when its last pass's tracks do not agree with the result as
        a tracked fit must. The fit returned is of the result, its inliers those tracks within
        the homography's ``threshold_px`` of it (errors in the frame, as for a tracked fit); the
        matches pair the target's corners with where they were found in the frame.
        """
        self.checks += 1
        hp, tp = self.params.homography, self.tracking
        passes = max(1, self.params.refine_passes)
        last = refine_passes(
            self._target, grey, H, hp.min_inliers, passes, guard=guard, strict=False
        )[-1]
        src, found = last.target_points, last.current_points
        if len(src) < hp.min_inliers:
            return None
        err = transfer_errors(last.H, src, found)
        inliers = err < hp.threshold_px
        rms = float(np.sqrt(np.mean(err[inliers] ** 2))) if inliers.any() else math.inf
        fit = HomographyFit(last.H, inliers, len(src), rms)
        if fit.n_inliers < hp.min_inliers or fit.inlier_ratio < tp.min_inlier_ratio:
            return None
        if fit.rms_px > tp.max_rms_px:
            return None
        return fit, Matches(src, found, np.zeros(len(src)))

    def _doubtful(self, fit: HomographyFit, tracked: int) -> bool:
        """Whether a tracked homography is to be checked against the target."""
        tp = self.tracking
        return (
            fit.inlier_ratio < tp.min_inlier_ratio  # many tracks went astray
            or fit.rms_px > tp.max_rms_px
            or tracked < tp.min_kept_ratio * self._placed  # the view moved on
            or self._since_check + 1 >= tp.reanchor_every  # drift
            or motion_px(fit.H, self._H, self._corners) < REST_PX
        )

    def estimate(self, image: np.ndarray, t: float = 0.0) -> Estimate:
        """Track (or re-anchor) and decompose one image; never raises for an unusable image."""
        grey = to_grey(self.full.undistort_image(image))
        if self._prev is None or image.shape[1::-1] != self.size:
            return self._anchor(image, grey, t)
        t0 = time.perf_counter()
        if self._resting:  # no tracking: the frame is registered to the target directly
            registered = self._register(grey, self._H, guard=False)
            if registered is not None:
                return self._registered(
                    t, image, grey, *registered, {"fit": time.perf_counter() - t0}
                )
            self._resting = False  # moved too far for that: track
        target, tracked = self._track(grey)
        t_track = time.perf_counter() - t0
        t0 = time.perf_counter()
        try:
            fit = fit_homography_robust(target, tracked, self.params.homography, self.size)
        except EstimationError:
            return self._anchor(image, grey, t)
        if self._doubtful(fit, len(tracked)):
            registered = self._register(grey, fit.H)
            if registered is None:
                return self._anchor(image, grey, t)
            timings = {"tracking": t_track, "fit": time.perf_counter() - t0}
            return self._registered(t, image, grey, *registered, timings)
        near = transfer_errors(fit.H, target, tracked)
        keep = fit.inliers & (near < self.tracking.max_residual_px)
        self._target_pts, self._current_pts = target[keep], tracked[keep]
        self._H_before, self._H = self._H, fit.H
        self._prev = grey
        self._since_check += 1
        timings = {"tracking": t_track, "fit": time.perf_counter() - t0}
        matches = Matches(target, tracked, np.zeros(len(target)))  # fit.inliers indexes these
        return self._interpret(t, image, fit, matches, timings)

    def _registered(
        self,
        t: float,
        image: np.ndarray,
        grey: np.ndarray,
        fit: HomographyFit,
        matches: Matches,
        timings: dict[str, float],
    ) -> Estimate:
        """The estimate of a frame registered to the target; tracking starts afresh from it."""
        self._resting = motion_px(fit.H, self._H, self._corners) < REST_PX
        self._place(fit.H, grey)
        return self._interpret(t, image, fit, matches, timings)

    def _interpret(
        self,
        t: float,
        image: np.ndarray,
        fit: HomographyFit,
        matches: Matches,
        timings: dict[str, float],
    ) -> Estimate:
        frame = self.full.next_frame()
        t0 = time.perf_counter()
        est = self.full.interpret(t, frame, image, fit.H, fit, matches)
        est.timings_s = {**timings, "epipoles": time.perf_counter() - t0}
        est.measurement = est.measurement.with_timings(**est.timings_s)
        return est


def make_estimator(
    target_image: np.ndarray, camera: Camera, params: EstimatorParams
) -> Estimator | TrackingEstimator:
    """The front end ``params.frontend`` names: ``tracking`` (the default) or ``features``."""
    if params.frontend == "tracking":
        return TrackingEstimator(target_image, camera, params)
    return Estimator(target_image, camera, params)
