"""Calibration files: OpenCV FileStorage (YAML or JSON) and ROS ``camera_info`` YAML.

Reading is bounded and strict: a file larger than :data:`MAX_CALIBRATION_BYTES` is refused,
YAML anchors and aliases are refused (a few hundred bytes of aliases can expand to gigabytes),
and every matrix must hold finite numbers, as many as its ``rows`` x ``cols`` say. Every
failure is one :class:`~hbvs.core.errors.InputError` line naming the file.
"""

from __future__ import annotations

import math
import numbers
import re
import stat
from pathlib import Path

import cv2
import numpy as np
import yaml

from hbvs.core.camera import Camera
from hbvs.core.errors import GeometryError, InputError

#: Largest calibration file read, bytes (a calibration is under 2 KB).
MAX_CALIBRATION_BYTES = 256 * 1024
#: Largest image side a calibration may describe, pixels.
MAX_IMAGE_SIDE = 65_536


def _number_list(values: object, what: str, path: Path) -> np.ndarray:
    """A flat list of finite numbers, or an :class:`InputError` naming what is wrong."""
    if isinstance(values, np.ndarray):
        values = values.ravel().tolist()
    if not isinstance(values, list | tuple):
        raise InputError(f"{path}: {what} must be a list of numbers, got {type(values).__name__}")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise InputError(f"{path}: {what} must hold numbers only, got {v!r:.40}")
        if not math.isfinite(float(v)):
            raise InputError(f"{path}: {what} must hold finite numbers, got {v!r}")
    return np.asarray(values, dtype=float)


def _matrix(values: object, rows: int, cols: int | None, what: str, path: Path) -> np.ndarray:
    if values is None:
        arr = np.zeros(0)
    else:
        arr = _number_list(values, what, path)
    size = rows * cols if cols is not None else arr.size
    if arr.size != size or arr.size == 0:
        raise InputError(
            f"{path}: {what} must hold {rows}x{cols if cols else 'N'} finite numbers, "
            f"got {arr.size}: is this a camera calibration file?"
        )
    return arr.reshape(rows, -1)


def _image_side(value: object, what: str, path: Path) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{path}: {what} must be a whole number of pixels, got {value!r:.40}")
    f = float(value)
    if not (math.isfinite(f) and f == int(f) and 0 < f <= MAX_IMAGE_SIDE):
        raise InputError(
            f"{path}: {what} must be a whole number of pixels in 1..{MAX_IMAGE_SIDE}, got {value!r}"
        )
    return int(f)


def _why(exc: Exception) -> str:
    """The gist of an OpenCV error on one line (without its source file and error code)."""
    lines = str(exc).strip().splitlines() or [type(exc).__name__]
    return re.sub(r"^OpenCV\([^)]*\) \S+: error: \([^)]*\) ", "", lines[-1])[:120]


def _from_opencv(path: Path) -> Camera:
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:
        raise InputError(f"{path}: not a readable OpenCV calibration file ({_why(exc)})") from None
    try:
        return _read_opencv(fs, path)
    except (cv2.error, SystemError) as exc:
        raise InputError(f"{path}: malformed OpenCV calibration file ({_why(exc)})") from None
    finally:
        fs.release()


def _read_opencv(fs: cv2.FileStorage, path: Path) -> Camera:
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
    dist = np.zeros(5)
    if not d_node.empty():
        dist = _matrix(d_node.mat(), 1, None, "distortion_coefficients", path).ravel()
    w, h = fs.getNode("image_width"), fs.getNode("image_height")
    if w.empty() or h.empty() or not (w.isInt() or w.isReal()) or not (h.isInt() or h.isReal()):
        raise InputError(f"{path}: image_width and image_height must be numbers")
    width = _image_side(w.real(), "image_width", path)
    height = _image_side(h.real(), "image_height", path)
    return _camera_or_error(width, height, K, dist, path)


def _camera_or_error(
    width: int, height: int, K: np.ndarray, dist: np.ndarray, path: Path
) -> Camera:
    try:
        return Camera(width, height, K, dist)
    except GeometryError as exc:
        raise InputError(f"{path}: {exc}") from None


def _ros_matrix(data: dict, key: str, rows: int, cols: int | None, path: Path) -> np.ndarray:
    """``data[key]``, a ROS ``{rows, cols, data}`` table, as a checked matrix."""
    entry = data.get(key)
    if not isinstance(entry, dict):
        raise InputError(f"{path}: {key} must be a table with rows, cols and data")
    values = _number_list(entry.get("data"), f"{key}.data", path)
    shape = []
    for k in ("rows", "cols"):
        v = entry.get(k)
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 1000:
            raise InputError(f"{path}: {key}.{k} must be a small whole number, got {v!r:.40}")
        shape.append(v)
    if len(shape) == 2 and shape[0] * shape[1] != values.size:
        raise InputError(
            f"{path}: {key} says {shape[0]}x{shape[1]} but holds {values.size} numbers"
        )
    if len(shape) == 2 and cols is not None and tuple(shape) != (rows, cols):
        raise InputError(
            f"{path}: {key} must be {rows}x{cols}, the file says {shape[0]}x{shape[1]}"
        )
    return _matrix(values, rows, cols, key, path)


def _from_ros(path: Path, data: dict) -> Camera:
    if "camera_matrix" not in data or "image_width" not in data or "image_height" not in data:
        raise InputError(
            f"{path}: not a ROS camera_info file (needs image_width, image_height, "
            "camera_matrix.data)"
        )
    width = _image_side(data["image_width"], "image_width", path)
    height = _image_side(data["image_height"], "image_height", path)
    K = _ros_matrix(data, "camera_matrix", 3, 3, path)
    dist = np.zeros(5)
    entry = data.get("distortion_coefficients")
    if entry is not None and not (isinstance(entry, dict) and "data" not in entry):
        dist = _ros_matrix(data, "distortion_coefficients", 1, None, path).ravel()
    model = data.get("distortion_model", "plumb_bob")
    if model not in ("plumb_bob", "rational_polynomial"):
        raise InputError(
            f"{path}: distortion model {model!r:.40} is not supported (plumb_bob only)"
        )
    return _camera_or_error(width, height, K, dist, path)


def _read_text(path: Path) -> str:
    if not path.exists():
        raise InputError(f"calibration file not found: {path}")
    if path.is_dir():
        raise InputError(f"expected a calibration file, got a folder: {path}")
    if not stat.S_ISREG(path.stat().st_mode):
        raise InputError(f"calibration path {path} is not a regular file (a device or a pipe?)")
    try:
        with path.open("rb") as f:
            data = f.read(MAX_CALIBRATION_BYTES + 1)
    except OSError as exc:
        raise InputError(f"cannot read the calibration file {path}: {exc.strerror}") from None
    if len(data) > MAX_CALIBRATION_BYTES:
        raise InputError(
            f"{path} is larger than {MAX_CALIBRATION_BYTES // 1024} KB: not a calibration file"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file (a calibration is YAML or JSON)") from None


def safe_yaml(text: str, path: Path) -> object:
    """Parse YAML text that holds no anchors or aliases (refused: they can expand without
    bound); plain data only (``yaml.SafeLoader``).

    Raises
    ------
    InputError
        Not YAML, or it uses anchors or aliases.
    """
    try:
        for event in yaml.parse(text, Loader=yaml.SafeLoader):
            if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None):
                raise InputError(
                    f"{path}: YAML anchors and aliases (& and *) are not accepted in a "
                    "calibration file"
                )
        return yaml.load(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"{path}: not valid YAML or JSON ({first})") from None
    except RecursionError:
        raise InputError(f"{path}: YAML nested too deeply for a calibration file") from None


def load_camera(path: Path) -> Camera:
    """Read a calibration: OpenCV FileStorage (YAML or JSON) or ROS ``camera_info`` YAML.

    Raises
    ------
    InputError
        The file is missing, too large, unreadable, uses YAML aliases, or does not hold a
        3x3 camera matrix and an image size.
    """
    if not str(path).strip():
        raise InputError("the calibration path is empty")
    path = Path(path)
    text = _read_text(path)
    if text.lstrip().startswith("%YAML") or "opencv-matrix" in text:
        return _from_opencv(path)  # OpenCV's parser does not expand aliases
    data = safe_yaml(text, path)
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

    The file is written beside under a temporary name and then renamed, so a failure leaves
    any earlier file at ``path`` as it was.

    Raises
    ------
    InputError
        Unknown format, an extension other than ``.yaml``, ``.yml`` or ``.json``, or the file
        cannot be written.
    """
    path = Path(path)
    if fmt not in ("opencv", "ros"):
        raise InputError(f"unknown calibration format {fmt!r}; choose opencv or ros")
    if path.suffix.lower() not in (".yaml", ".yml", ".json"):
        raise InputError(f"{path}: a calibration file ends in .yaml, .yml or .json")
    tmp = path.with_name(f".{path.stem}.hbvs-tmp{path.suffix}")
    try:
        if fmt == "ros":
            tmp.write_text(yaml.safe_dump(_ros_doc(camera, path.stem), sort_keys=False), "utf-8")
        else:
            _write_opencv(camera, tmp, extra)
        if not tmp.is_file():
            raise OSError("nothing was written")
        tmp.replace(path)  # a complete file or none: an old calibration is kept on failure
    except (OSError, cv2.error) as exc:
        tmp.unlink(missing_ok=True)
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise InputError(
            f"cannot write the calibration to {path}: {why.splitlines()[-1]}"
        ) from None
    return path


def _ros_doc(camera: Camera, name: str) -> dict:
    K = camera.K
    P = np.hstack([K, np.zeros((3, 1))])
    return {
        "image_width": camera.width,
        "image_height": camera.height,
        "camera_name": name,
        "camera_matrix": {"rows": 3, "cols": 3, "data": K.ravel().tolist()},
        "distortion_model": "plumb_bob",
        "distortion_coefficients": {"rows": 1, "cols": 5, "data": _plumb_bob(camera.dist)},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": np.eye(3).ravel().tolist()},
        "projection_matrix": {"rows": 3, "cols": 4, "data": P.ravel().tolist()},
    }


def _write_opencv(camera: Camera, path: Path, extra: dict[str, float] | None) -> None:
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    try:
        if not fs.isOpened():
            raise OSError(f"cannot open {path} for writing")
        fs.write("image_width", camera.width)
        fs.write("image_height", camera.height)
        fs.write("camera_matrix", camera.K)
        fs.write("distortion_coefficients", camera.dist.reshape(-1, 1))
        for key, value in (extra or {}).items():
            fs.write(key, float(value))
    finally:
        fs.release()


def _plumb_bob(dist: np.ndarray) -> list[float]:
    d = np.zeros(5)
    d[: min(5, dist.size)] = dist[:5]
    return d.tolist()
