"""Pinhole camera: intrinsics and lens distortion.

Pixel coordinates follow OpenCV: origin at the centre of the top-left pixel, x right, y down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import yaml

from hbvs.errors import GeometryError, InputError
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


# --- calibration files ------------------------------------------------------------------------


def _matrix(values: object, rows: int, cols: int | None, what: str, path: Path) -> np.ndarray:
    arr = np.asarray(values, dtype=float).ravel() if values is not None else np.zeros(0)
    size = rows * cols if cols is not None else arr.size
    if arr.size != size or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise InputError(
            f"{path}: {what} must hold {rows}x{cols if cols else 'N'} finite numbers, "
            f"got {arr.size}: is this a camera calibration file?"
        )
    return arr.reshape(rows, -1)


def _from_opencv(path: Path) -> Camera:
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:
        raise InputError(f"{path}: not a readable OpenCV calibration file ({exc})") from None
    try:
        if not fs.isOpened():
            raise InputError(f"{path}: cannot open it as an OpenCV calibration file")
        K_node = fs.getNode("camera_matrix")
        if K_node.empty():
            K_node = fs.getNode("K")
        if K_node.empty():
            raise InputError(f"{path}: no camera_matrix in this file: is it a calibration file?")
        K = _matrix(K_node.mat(), 3, 3, "camera_matrix", path)
        d_node = fs.getNode("distortion_coefficients")
        if d_node.empty():
            d_node = fs.getNode("D")
        dist = d_node.mat().ravel() if not d_node.empty() else np.zeros(5)
        w, h = fs.getNode("image_width"), fs.getNode("image_height")
        if w.empty() or h.empty():
            raise InputError(f"{path}: image_width and image_height are missing")
        return _camera_or_error(int(w.real()), int(h.real()), K, dist, path)
    finally:
        fs.release()


def _camera_or_error(
    width: int, height: int, K: np.ndarray, dist: np.ndarray, path: Path
) -> Camera:
    try:
        return Camera(width, height, K, dist)
    except GeometryError as exc:
        raise InputError(f"{path}: {exc}") from None


def _from_ros(path: Path, data: dict) -> Camera:
    try:
        K_vals = data["camera_matrix"]["data"]
        width, height = int(data["image_width"]), int(data["image_height"])
    except (KeyError, TypeError, ValueError):
        raise InputError(
            f"{path}: not a ROS camera_info file (needs image_width, image_height, "
            "camera_matrix.data)"
        ) from None
    K = _matrix(K_vals, 3, 3, "camera_matrix", path)
    dist_entry = data.get("distortion_coefficients") or {}
    dist = np.asarray(dist_entry.get("data", [0.0] * 5) if isinstance(dist_entry, dict) else [])
    model = data.get("distortion_model", "plumb_bob")
    if model not in ("plumb_bob", "rational_polynomial"):
        raise InputError(f"{path}: distortion model {model!r} is not supported (plumb_bob only)")
    return _camera_or_error(width, height, K, dist, path)


def load_camera(path: Path) -> Camera:
    """Read a calibration: OpenCV FileStorage (YAML or JSON) or ROS ``camera_info`` YAML.

    Raises
    ------
    InputError
        The file is missing, unreadable, or does not hold a 3x3 camera matrix and an image size.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"calibration file not found: {path}")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the calibration file {path}: {exc}") from None
    if text.lstrip().startswith("%YAML") or "opencv-matrix" in text:
        return _from_opencv(path)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: not valid YAML or JSON ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: not a camera calibration file (no key-value content)")
    return _from_ros(path, data)


def save_camera(
    camera: Camera, path: Path, fmt: str = "opencv", extra: dict[str, float] | None = None
) -> Path:
    """Write a calibration as OpenCV FileStorage (``.yaml``/``.yml``/``.json``) or ROS YAML.

    Parameters
    ----------
    camera : Camera
        The calibration.
    path : pathlib.Path
        Output file; for ``fmt="opencv"`` its extension picks YAML or JSON.
    fmt : {"opencv", "ros"}
        File convention.
    extra : dict, optional
        Scalars stored beside (OpenCV format only), e.g. ``avg_reprojection_error``.
    """
    path = Path(path)
    if fmt == "ros":
        K = camera.K
        P = np.hstack([K, np.zeros((3, 1))])
        doc = {
            "image_width": camera.width,
            "image_height": camera.height,
            "camera_name": path.stem,
            "camera_matrix": {"rows": 3, "cols": 3, "data": K.ravel().tolist()},
            "distortion_model": "plumb_bob",
            "distortion_coefficients": {"rows": 1, "cols": 5, "data": _plumb_bob(camera.dist)},
            "rectification_matrix": {"rows": 3, "cols": 3, "data": np.eye(3).ravel().tolist()},
            "projection_matrix": {"rows": 3, "cols": 4, "data": P.ravel().tolist()},
        }
        path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
        return path
    if fmt != "opencv":
        raise InputError(f"unknown calibration format {fmt!r}; choose opencv or ros")
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    try:
        fs.write("image_width", camera.width)
        fs.write("image_height", camera.height)
        fs.write("camera_matrix", camera.K)
        fs.write("distortion_coefficients", camera.dist.reshape(-1, 1))
        for key, value in (extra or {}).items():
            fs.write(key, float(value))
    finally:
        fs.release()
    return path


def _plumb_bob(dist: np.ndarray) -> list[float]:
    d = np.zeros(5)
    d[: min(5, dist.size)] = dist[:5]
    return d.tolist()
