"""Epipoles from a checkerboard rig in the scene (the report's calibration rig).

The board's inner corners are found once in the target image. In a current image they are
predicted through the homography and refined to sub-pixel accuracy; the board's pose in each
image (PnP with the known intrinsics) gives the relative camera pose, and so the epipoles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from pydantic import Field

from hbvs.core.camera import Camera
from hbvs.core.errors import EstimationError
from hbvs.core.geometry import transfer_points
from hbvs.core.imageio import to_grey
from hbvs.core.params import Params
from hbvs.vision.calibrate import board_points, find_board

_SUBPIX = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-3)


class RigParams(Params):
    """The checkerboard rig."""

    cols: int = Field(8, ge=3, le=100, description="inner corners along a row")
    rows: int = Field(6, ge=3, le=100, description="inner corners along a column")
    square_m: float = Field(0.03, gt=0, le=10, description="side of a square, metres")
    every: int = Field(4, ge=1, le=10_000, description="compute the rig epipoles every N-th frame")
    mask_margin: float = Field(
        1.5, ge=0, le=100, description="features masked this many squares around"
    )

    @property
    def pattern(self) -> tuple[int, int]:
        """``(cols, rows)`` of inner corners, as OpenCV wants it."""
        return self.cols, self.rows


@dataclass(frozen=True)
class RigEpipoles:
    """Epipoles from the rig, in centred pixels, and the relative pose they come from.

    Attributes
    ----------
    e_cx, e_tx : float
        Current and target epipole x-coordinates, centred pixels.
    position_m : numpy.ndarray
        Current camera centre in the target camera frame, metres (x, y, z).
    """

    e_cx: float
    e_tx: float
    position_m: np.ndarray


def _pose(obj: np.ndarray, corners: np.ndarray, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    pts = corners.astype(np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, pts, camera.K, camera.dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise EstimationError("the rig's pose could not be solved (PnP failed)")
    rvec, tvec = cv2.solvePnPRefineLM(obj, pts, camera.K, camera.dist, rvec, tvec)
    return cv2.Rodrigues(rvec)[0], tvec.ravel()


class RigModel:
    """A board of known geometry seen in the target image: epipoles from its corners.

    Parameters
    ----------
    target_corners : numpy.ndarray
        The board's inner corners in the target image, N x 2 pixels (raw, as the camera sees).
    camera : Camera
        Intrinsics and distortion.
    params : RigParams
        Board geometry.
    """

    def __init__(self, target_corners: np.ndarray, camera: Camera, params: RigParams) -> None:
        self.params = params
        self.camera = camera
        self.target_corners = np.asarray(target_corners, dtype=float).reshape(-1, 2)
        self.object_points = board_points(params.pattern, params.square_m)
        self.R_t, self.t_t = _pose(self.object_points, self.target_corners, camera)

    def epipoles(self, corners: np.ndarray) -> RigEpipoles:
        """Epipoles from the board's corners in a current image (same order as the target's)."""
        R_c, t_c = _pose(self.object_points, corners, self.camera)
        # camera centres in the board frame, then each in the other camera's frame
        centre_c = -R_c.T @ t_c
        centre_t = -self.R_t.T @ self.t_t
        X = self.R_t @ centre_c + self.t_t  # current centre, target camera frame
        Y = R_c @ centre_t + t_c  # target centre, current camera frame
        fx = self.camera.alpha_x
        e_tx = fx * X[0] / X[2] if X[2] != 0 else math.copysign(math.inf, X[0])
        e_cx = fx * Y[0] / Y[2] if Y[2] != 0 else math.copysign(math.inf, Y[0])
        return RigEpipoles(float(e_cx), float(e_tx), X)


class Rig(RigModel):
    """A checkerboard found in the target image and tracked into current images.

    Parameters
    ----------
    target_image : numpy.ndarray
        The target image (the board must be fully visible in it).
    camera : Camera
        Intrinsics and distortion.
    params : RigParams
        Board geometry and how often it is used.

    Raises
    ------
    EstimationError
        The board is not found in the target image.
    """

    def __init__(self, target_image: np.ndarray, camera: Camera, params: RigParams) -> None:
        corners = find_board(to_grey(target_image), params.pattern)
        if corners is None:
            raise EstimationError(
                f"the {params.cols}x{params.rows} rig was not found in the target image: "
                "check the rig's inner-corner counts, or choose another epipole source"
            )
        super().__init__(corners, camera, params)

    def mask(self, shape: tuple[int, int]) -> np.ndarray:
        """An 8-bit mask of the target image that is 0 on the board (and a margin), else 255."""
        m = np.full(shape[:2], 255, np.uint8)
        c, r = self.params.pattern
        grid = self.target_corners.reshape(r, c, 2)
        quad = np.array([grid[0, 0], grid[0, -1], grid[-1, -1], grid[-1, 0]])
        centre = quad.mean(axis=0)
        # grow the inner-corner quad by (1 + margin) squares on each side
        span = max(c - 1, r - 1)
        grow = 1.0 + 2.0 * (1.0 + self.params.mask_margin) / span
        poly = centre + (quad - centre) * grow
        cv2.fillConvexPoly(m, np.round(poly).astype(np.int32), 0)
        return m

    def find(self, image: np.ndarray, H_pixels: np.ndarray) -> np.ndarray:
        """The board's corners in a current image: predicted through ``H``, then refined.

        Raises
        ------
        EstimationError
            The predicted board is not fully inside the image, or its refinement moved the
            corners too far from the prediction.
        """
        grey = to_grey(image)
        predicted = transfer_points(H_pixels, self.target_corners)
        if not self.camera.contains(predicted, 4.0).all():
            raise EstimationError("the rig is not fully in view")
        rows = predicted.reshape(self.params.rows, -1, 2)
        spacing = float(np.median(np.linalg.norm(np.diff(rows, axis=1), axis=2)))
        win = int(np.clip(spacing * 0.4, 2, 11))
        refined = cv2.cornerSubPix(
            grey, predicted.astype(np.float32).reshape(-1, 1, 2), (win, win), (-1, -1), _SUBPIX
        ).reshape(-1, 2)
        if np.median(np.linalg.norm(refined - predicted, axis=1)) > 0.5 * spacing:
            raise EstimationError("the rig corners could not be refined (blur or occlusion)")
        return refined.astype(float)
