"""Pinhole camera: intrinsics and lens distortion.

Pixel coordinates follow OpenCV: origin at the centre of the top-left pixel, x right, y down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hbvs.errors import GeometryError
from hbvs.geometry import intrinsic_matrix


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
        if self.width <= 0 or self.height <= 0:
            raise GeometryError(f"image size must be positive, got {self.width}x{self.height}")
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
