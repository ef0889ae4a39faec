"""The vision front end: current image (against the target) -> Measurement.

Features of the target are computed once. Each current image is matched against them, a robust
homography is fitted and refitted with our DLT, refined by guarded rectify-and-track passes
(:mod:`hbvs.vision.refine`), and the epipoles come from the chosen source:

- ``homography`` (default): the planar decomposition of ``K^-1 H K`` (no F, no rig); the wall's
  orientation is the prior ``wall_tilt_deg`` until the frames show which of the two
  decomposition candidates keeps a constant normal (:class:`NormalTracker`);
- ``fundamental``: a robust 8-point ``F``, refused when the matches lie on one plane;
- ``rig``: a checkerboard in the scene, every ``rig.every``-th frame, held in between.

Points are undistorted before estimation when the camera has lens distortion.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.errors import EstimationError
from hbvs.core.imageio import to_grey
from hbvs.core.measurement import Measurement
from hbvs.vision.features import Features, Matches, TargetMatcher, detect, make_detector
from hbvs.vision.guard import Refinement
from hbvs.vision.homography import HomographyFit, fit_homography_robust
from hbvs.vision.interpret import Estimate, Interpreter, NormalTracker
from hbvs.vision.params import EpipoleSource, EstimatorParams
from hbvs.vision.refine import TargetCorners, refine_passes
from hbvs.vision.rig import Rig

__all__ = [
    "EpipoleSource",
    "Estimate",
    "Estimator",
    "EstimatorParams",
    "NormalTracker",
    "estimate_pair",
]

#: OpenCV's SIFT reports keypoints this far (pixels, in x and in y) right of and below where
#: they are in the pixel-centre convention: its first octave is the image upsampled twice, whose
#: pixel ``i`` lies at ``i / 2 - 0.25`` of the image, and it reports ``i / 2``. The offset is the
#: same in both images, so it cancels for a pure translation but not under a zoom ``s`` or a
#: rotation: there the fitted homography absorbs a shift of ``(I - A) (0.25, 0.25)`` pixels
#: (``A`` the local linear part), 0.5 px at a zoom of 2.5x.
SIFT_OFFSET_PX = 0.25


def keypoint_positions(features: Features) -> np.ndarray:
    """Keypoint positions in the pixel-centre convention (SIFT's offset removed), N x 2."""
    if features.detector == "sift":
        return features.points - SIFT_OFFSET_PX
    return features.points


class Estimator:
    """Turns current images into measurements against one target image.

    Parameters
    ----------
    target_image : numpy.ndarray
        The image taken at the target pose (grey or BGR, 8-bit).
    camera : Camera
        Intrinsics (and distortion) of the camera, at the images' resolution.
    params : EstimatorParams
        Front-end settings.
    strict : bool
        Judge the refinement as :func:`hbvs.vision.refine.refine_homography` does with
        ``strict=True`` (the default: an image against the target, the robust fit protected). The
        tracking front end's anchors pass ``False``: they register frames of one camera in one
        scene, ending at the target, where the gains of the refinement lie below the tracks'
        noise and the paired test cannot see them (in the MuJoCo world it left the robust fit's
        bias: 0.37 mm at the end of the default run against 0.07 mm).

    Raises
    ------
    InputError
        The target image does not have the calibration's size.
    EstimationError
        The target has too little texture, or the rig is not found in it.
    """

    def __init__(
        self,
        target_image: np.ndarray,
        camera: Camera,
        params: EstimatorParams,
        *,
        strict: bool = True,
    ) -> None:
        self.params = params
        self.strict = strict
        self.camera = camera
        h, w = target_image.shape[:2]
        camera.check_image_size(w, h, "target image")
        self._detector = make_detector(params.features)
        self._maps = (
            cv2.initUndistortRectifyMap(camera.K, camera.dist, None, camera.K, (w, h), cv2.CV_16SC2)
            if camera.has_distortion
            else None
        )
        self.rig: Rig | None = None
        mask = np.full((h, w), 255, np.uint8)
        for x, y, mw, mh in params.mask:
            mask[max(0, y) : y + mh, max(0, x) : x + mw] = 0
        if params.epipoles == "rig":
            self.rig = Rig(target_image, camera, params.rig)
            mask &= self.rig.mask((h, w))
        self.target_image = target_image
        self.target_mask = mask
        raw = detect(target_image, params.features, mask, self._detector)
        if len(raw) < params.features.min_features:
            raise EstimationError(
                f"the target image has too little texture: {len(raw)} features, need "
                f"{params.features.min_features}; choose a textured view"
            )
        self.target = Features(
            camera.undistort_points(keypoint_positions(raw)), raw.descriptors, raw.detector
        )
        self._matcher = TargetMatcher(self.target, params.features)
        self._corners: TargetCorners | None = None
        self.interpreter = Interpreter(camera, params, self.rig)
        self._frame = 0

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` of the images."""
        return self.camera.width, self.camera.height

    def undistort_image(self, image: np.ndarray) -> np.ndarray:
        """The image with lens distortion removed (the image itself for an ideal camera)."""
        if self._maps is None:
            return image
        return cv2.remap(image, *self._maps, cv2.INTER_LINEAR)

    def next_frame(self) -> int:
        """Count one camera frame; returns its index (the rig source uses every N-th)."""
        frame = self._frame
        self._frame += 1
        return frame

    def interpret(
        self,
        t: float,
        frame: int,
        image: np.ndarray,
        H: np.ndarray,
        fit: HomographyFit,
        matches: Matches,
    ) -> Estimate:
        """Decompose a fitted homography of ``image`` into the estimate (epipoles, pose)."""
        return self.interpreter.interpret(
            t, frame, H, fit, matches, lambda: self.rig.find(image, self._distorted_homography(H))
        )

    def measure(self, image: np.ndarray, t: float) -> Measurement:
        """The measurement of one image (what the loop's sensor needs)."""
        return self.estimate(image, t).measurement

    def estimate(self, image: np.ndarray, t: float = 0.0) -> Estimate:
        """Match, fit and decompose one current image; never raises for an unusable image.

        An image the front end cannot use gives an invalid measurement whose ``reason`` says why.
        """
        timings: dict[str, float] = {}
        frame = self.next_frame()
        h, w = image.shape[:2]
        if (w, h) != self.size:
            msg = f"the image is {w}x{h} but the calibration is for {self.size[0]}x{self.size[1]}"
            return Estimate(Measurement.invalid(t, msg), timings_s=timings)
        t0 = time.perf_counter()
        raw = detect(image, self.params.features, None, self._detector)
        timings["features"] = time.perf_counter() - t0
        if len(raw) < self.params.features.min_features:
            msg = (
                f"the image has too little texture: {len(raw)} features, "
                f"need {self.params.features.min_features}"
            )
            return Estimate(Measurement.invalid(t, msg), timings_s=timings)
        points = self.camera.undistort_points(keypoint_positions(raw))
        current = Features(points, raw.descriptors, raw.detector)
        t0 = time.perf_counter()
        matches = self._matcher.match(current)
        timings["matching"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        try:
            fit = fit_homography_robust(
                matches.target, matches.current, self.params.homography, self.size
            )
        except EstimationError as exc:
            timings["fit"] = time.perf_counter() - t0
            return Estimate(Measurement.invalid(t, str(exc)), matches=matches, timings_s=timings)
        t1 = time.perf_counter()
        passes = self.refine(image, fit.H)
        H = passes[-1].H if passes else fit.H
        timings["refine"] = time.perf_counter() - t1  # a part of "fit"
        timings["fit"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        est = self.interpret(t, frame, image, H, fit, matches)
        timings["epipoles"] = time.perf_counter() - t0
        est.timings_s = timings
        est.refinements = passes
        est.measurement = est.measurement.with_timings(**timings)
        return est

    def refine(self, image: np.ndarray, H: np.ndarray) -> tuple[Refinement, ...]:
        """Up to ``refine_passes`` guarded rectify-and-track passes from ``H``, each from the last.

        See :func:`hbvs.vision.refine.refine_homography`; a pass whose refined homography the
        held-out tracks do not favour leaves ``H`` as it was, and a further pass runs only while
        the last one was still converging (:func:`hbvs.vision.refine.converging`).
        """
        if self.params.refine_passes == 0:
            return ()
        corners = self._target_corners()
        current = to_grey(self.undistort_image(image))
        hp = self.params.homography
        passes = self.params.refine_passes
        return refine_passes(corners, current, H, hp.min_inliers, passes, strict=self.strict)

    def _target_corners(self) -> TargetCorners:
        if self._corners is None:
            grey = to_grey(self.undistort_image(self.target_image))
            self._corners = TargetCorners(grey, self.target_mask)
        return self._corners

    def track_points(self) -> np.ndarray:
        """Corners of the (undistorted) target to track, N x 2 pixels (Shi-Tomasi, found once)."""
        return self._target_corners().points

    def _distorted_homography(self, H: np.ndarray) -> np.ndarray:
        """A homography good enough to predict raw (distorted) rig corners from raw ones."""
        if not self.camera.has_distortion:
            return H
        assert self.rig is not None
        src = self.rig.target_corners
        dst = self.camera.distort_points(
            cv2.perspectiveTransform(
                self.camera.undistort_points(src).reshape(-1, 1, 2), H
            ).reshape(-1, 2)
        )
        Hd, _ = cv2.findHomography(src, dst, 0)
        return Hd if Hd is not None else H


def estimate_pair(
    target: np.ndarray,
    current: np.ndarray,
    camera: Camera,
    params: EstimatorParams | None = None,
) -> Estimate:
    """Estimate the homography (and epipoles) of one image pair.

    Unlike :meth:`Estimator.estimate`, an unusable pair raises instead of returning an invalid
    measurement.

    Raises
    ------
    InputError
        The images do not have the camera's size.
    EstimationError
        Too little texture, too few matches or inliers, or a degenerate homography.
    """
    h, w = current.shape[:2]
    camera.check_image_size(w, h, "current image")
    est = Estimator(target, camera, params or EstimatorParams()).estimate(current)
    if not est.measurement.valid:
        raise EstimationError(est.measurement.reason)
    return est
