"""Pinhole camera: intrinsics and lens distortion.

Pixel coordinates follow OpenCV: origin at the centre of the top-left pixel, x right, y down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from hbvs.core.errors import GeometryError, InputError
from hbvs.core.geometry import intrinsic_matrix

#: The longest focal length a camera may have, in units of its larger image side (a field of
#: view of 0.06 deg): a calibration beyond it is a mistake, and its estimates are nonsense.
MAX_FOCAL_RATIO = 1000.0
#: Larger distortion coefficients are no lens's (calibrations of wide lenses reach tens).
MAX_DISTORTION = 1e4


@dataclass(frozen=True)
class Camera:
    """Intrinsics of one camera at one resolution.

    Attributes
    ----------
    width, height : int
        Image size, pixels.
    K : numpy.ndarray
        Camera matrix ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``, pixels.
    dist : numpy.ndarray
        OpenCV / ROS ``plumb_bob`` distortion ``(k1, k2, p1, p2, k3)``; zeros for none.
    """

    width: int
    height: int
    K: np.ndarray
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self) -> None:
        K = np.asarray(self.K, dtype=float)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)):
            raise GeometryError(f"camera matrix must be a finite 3x3 matrix, got shape {K.shape}")
        if K[0, 0] <= 0 or K[1, 1] <= 0 or K[2, 2] != 1 or K[1, 0] or K[2, 0] or K[2, 1]:
            raise GeometryError(
                "camera matrix must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0"
            )
        dist = np.asarray(self.dist, dtype=float).ravel()
        if dist.size not in (4, 5, 8, 12, 14) or not np.all(np.isfinite(dist)):
            raise GeometryError(
                f"distortion must hold 4, 5, 8, 12 or 14 finite coefficients, got {dist.size}"
            )
        if np.max(np.abs(dist), initial=0.0) > MAX_DISTORTION:
            raise GeometryError(
                f"distortion coefficients up to {np.max(np.abs(dist)):.3g} are not those of a "
                f"lens (at most {MAX_DISTORTION:g} in size): check the calibration"
            )
        if self.width <= 0 or self.height <= 0:
            raise GeometryError(f"image size must be positive, got {self.width}x{self.height}")
        side = max(self.width, self.height)
        if max(K[0, 0], K[1, 1]) > MAX_FOCAL_RATIO * side:
            raise GeometryError(
                f"focal lengths fx = {K[0, 0]:.4g}, fy = {K[1, 1]:.4g} px are not those of a "
                f"{self.width}x{self.height} camera (at most {MAX_FOCAL_RATIO:g} x {side} px, a "
                "field of view of 0.06 deg): check the calibration"
            )
        if not (
            -self.width <= K[0, 2] <= 2 * self.width and -self.height <= K[1, 2] <= 2 * self.height
        ):
            raise GeometryError(
                f"principal point ({K[0, 2]:.4g}, {K[1, 2]:.4g}) px lies far outside the "
                f"{self.width}x{self.height} image: check the calibration"
            )
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", dist)

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float) -> Camera:
        """Ideal camera of a given horizontal field of view (degrees).

        Square pixels, principal point at the image centre, no distortion.
        """
        if not 0.0 < hfov_deg < 180.0:
            raise GeometryError(f"horizontal field of view must be in (0, 180) deg, got {hfov_deg}")
        f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(width, height, intrinsic_matrix(f, f, (width - 1) / 2.0, (height - 1) / 2.0))

    @property
    def alpha_x(self) -> float:
        """Horizontal focal length ``fx``, pixels."""
        return float(self.K[0, 0])

    @property
    def principal_point(self) -> tuple[float, float]:
        """``(cx, cy)``, pixels."""
        return float(self.K[0, 2]), float(self.K[1, 2])

    @property
    def hfov(self) -> float:
        """Horizontal field of view, radians (ignoring distortion)."""
        return 2.0 * math.atan2(self.width / 2.0, self.alpha_x)

    @property
    def has_distortion(self) -> bool:
        """Whether any distortion coefficient is non-zero."""
        return bool(np.any(self.dist != 0.0))

    def corners(self) -> np.ndarray:
        """Image corners (top-left, top-right, bottom-right, bottom-left), N x 2 pixels."""
        w, h = self.width - 1.0, self.height - 1.0
        return np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])

    def contains(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Which pixel points (N x 2) lie in the image, at least ``margin`` pixels inside it.

        A point is inside when ``margin <= x <= width - 1 - margin`` and likewise for ``y``
        (pixel centres run from 0 to ``width - 1``); ``nan`` points are outside.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        return (
            (pts[:, 0] >= margin)
            & (pts[:, 0] <= self.width - 1 - margin)
            & (pts[:, 1] >= margin)
            & (pts[:, 1] <= self.height - 1 - margin)
        )

    def with_size(self, width: int, height: int) -> Camera:
        """The same camera at another resolution (intrinsics scaled; same field of view)."""
        sx, sy = width / self.width, height / self.height
        K = self.K.copy()
        K[0, :] *= sx
        K[1, :] *= sy
        # pixel centres: x' + 0.5 = s (x + 0.5)
        K[0, 2] += 0.5 * (sx - 1.0)
        K[1, 2] += 0.5 * (sy - 1.0)
        return Camera(width, height, K, self.dist)

    def check_image_size(self, width: int, height: int, what: str = "image") -> None:
        """Raise :class:`InputError` unless an image has this camera's size."""
        if (width, height) != (self.width, self.height):
            raise InputError(
                f"the {what} is {width}x{height} but the calibration is for "
                f"{self.width}x{self.height}: use a calibration made at this resolution"
            )

    def undistort_points(self, points: np.ndarray) -> np.ndarray:
        """Pixel points (N x 2) with lens distortion removed, still in pixels of ``K``."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 1, 2)
        if not self.has_distortion or len(pts) == 0:
            return pts.reshape(-1, 2)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)
        if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4
            out = cv2.undistortPointsIter(pts, self.K, self.dist, None, self.K, crit)
        else:  # OpenCV 5 takes the criteria directly
            out = cv2.undistortPoints(pts, self.K, self.dist, R=None, P=self.K, criteria=crit)
        return out.reshape(-1, 2)

    def distort_points(self, points: np.ndarray) -> np.ndarray:
        """Ideal pixel points (N x 2) -> where the distorting lens puts them, pixels."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if not self.has_distortion or len(pts) == 0:
            return pts
        Kinv = np.linalg.inv(self.K)
        norm = np.column_stack([pts, np.ones(len(pts))]) @ Kinv.T
        obj = norm.reshape(-1, 1, 3)
        out, _ = cv2.projectPoints(obj, np.zeros(3), np.zeros(3), self.K, self.dist)
        return out.reshape(-1, 2)
