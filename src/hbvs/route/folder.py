"""A route folder: what ``hbvs teach`` leaves and ``hbvs repeat`` follows.

Layout::

    ROUTE/
      route.json     the keys (pose, planes, homography from the previous key), the taught path
      camera.yaml    the camera's calibration (OpenCV FileStorage)
      config.toml    the configuration the route was taught with
      keys/key_000.png ...   the key images (image fidelity and real robots)
      log.csv, summary.json  the teaching run's log (true pose in simulation) and summary

``route.json`` (format ``hbvs-route``, version 1): each key has its ``index``, ``image`` (path
relative to the folder, or ``null`` in points fidelity), ``pose`` (odometry, route frame:
``x_m``, ``z_m``, ``phi_deg``), ``s_m`` (arc length along the taught path), ``planes`` (the
surfaces its frames registered on, ``n / d`` in the key's camera frame, 1/m, the most seen
first; empty where none could be had),
``H_from_previous`` (pixel homography from the previous key's image to this one's, or ``null``),
``reason`` (why it was taken) and, in simulation, ``truth`` (the true pose). ``path`` holds the
taught drive's odometry poses, ``path_truth`` its true poses (simulation).
"""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.camera_files import load_camera, save_camera
from hbvs.core.errors import HbvsWarning, InputError
from hbvs.core.geometry import Pose
from hbvs.core.imageio import read_image

FORMAT = "hbvs-route"
VERSION = 1
ROUTE_FILE = "route.json"
CAMERA_FILE = "camera.yaml"
KEYS_DIR = "keys"
#: A route file larger than this is refused unread (a route of 10 km at 10 Hz is ~60 MB).
MAX_ROUTE_BYTES = 200 * 1024 * 1024


@dataclass(frozen=True)
class Key:
    """One key of a route.

    Attributes
    ----------
    index : int
        Its place in the route (from 0).
    pose : Pose
        Odometry pose where it was taken, route frame, metres and radians.
    s_m : float
        Arc length of the taught path at the key, metres.
    image : str or None
        Its image, relative to the route folder (``None`` in points fidelity).
    planes : tuple of numpy.ndarray
        The surfaces its frames registered on, ``n / d`` in its camera frame, 1/m, the most
        seen first (a homography fits one surface; which one can change with the viewpoint).
    H_from_previous : numpy.ndarray or None
        Pixel homography from the previous key's image to this key's.
    reason : str
        Why it was taken (``start``, ``overlap``, ``inliers``, ``distance``, ``turn``, ``end``).
    truth : Pose or None
        The true pose (simulation).
    """

    index: int
    pose: Pose
    s_m: float
    image: str | None = None
    planes: tuple[np.ndarray, ...] = ()
    H_from_previous: np.ndarray | None = None
    reason: str = ""
    truth: Pose | None = None

    @property
    def plane(self) -> np.ndarray | None:
        """The most seen of its planes, or ``None``."""
        return self.planes[0] if self.planes else None


@dataclass(frozen=True)
class Route:
    """A taught route.

    Attributes
    ----------
    keys : tuple of Key
        In route order.
    path : numpy.ndarray
        The taught drive's odometry poses, N x 3 (``x`` m, ``z`` m, ``phi`` rad), route frame.
    camera : Camera
        The camera it was taught with.
    source : Mapping
        How it was taught (``{"kind": "simulation", "shape": "l", "fidelity": "image"}``).
    teach_time_s : float
        Duration of the teaching drive, seconds.
    path_truth : numpy.ndarray or None
        The true poses of the drive (simulation), N x 3.
    folder : pathlib.Path or None
        Where it was read from.
    skipped : tuple of str
        Keys left out on reading (their image missing or unreadable), with why.
    """

    keys: tuple[Key, ...]
    path: np.ndarray
    camera: Camera
    source: Mapping[str, Any] = field(default_factory=dict)
    teach_time_s: float = 0.0
    path_truth: np.ndarray | None = None
    folder: Path | None = None
    skipped: tuple[str, ...] = ()

    @property
    def length_m(self) -> float:
        """Length of the taught path, metres."""
        return float(np.linalg.norm(np.diff(self.path[:, :2], axis=0), axis=1).sum())

    def image_of(self, key: Key) -> np.ndarray:
        """The key's image, 8-bit grey (read from the folder)."""
        if key.image is None or self.folder is None:
            raise InputError(f"key {key.index} has no image (a points-fidelity route?)")
        return read_image(self.folder / key.image, grey=True)


def _pose_doc(pose: Pose) -> dict[str, float]:
    return {"x_m": pose.x, "z_m": pose.z, "phi_deg": math.degrees(pose.phi)}


def _path_doc(path: np.ndarray) -> dict[str, list[float]]:
    return {
        "x_m": [round(float(v), 6) for v in path[:, 0]],
        "z_m": [round(float(v), 6) for v in path[:, 1]],
        "phi_rad": [round(float(v), 6) for v in path[:, 2]],
    }


def key_image_name(index: int) -> str:
    """The file of key ``index`` in a route folder."""
    return f"{KEYS_DIR}/key_{index:03d}.png"


def route_document(route: Route) -> dict[str, Any]:
    """``route.json``'s content."""
    keys = []
    for k in route.keys:
        keys.append(
            {
                "index": k.index,
                "image": k.image,
                "pose": _pose_doc(k.pose),
                "s_m": k.s_m,
                "planes": [[float(v) for v in m] for m in k.planes],
                "H_from_previous": None
                if k.H_from_previous is None
                else np.asarray(k.H_from_previous, float).tolist(),
                "reason": k.reason,
                "truth": None if k.truth is None else _pose_doc(k.truth),
            }
        )
    return {
        "format": FORMAT,
        "version": VERSION,
        "source": dict(route.source),
        "camera": CAMERA_FILE,
        "teach_time_s": route.teach_time_s,
        "length_m": route.length_m,
        "keys": keys,
        "path": _path_doc(route.path),
        "path_truth": None if route.path_truth is None else _path_doc(route.path_truth),
    }


def write_route(folder: Path, route: Route) -> Path:
    """Write ``route.json`` and ``camera.yaml`` into ``folder`` (the key images are written as
    they are taken, :func:`key_image_name`); ``route.json`` is replaced whole, never half
    written. Returns its path.
    """
    folder = Path(folder)
    save_camera(route.camera, folder / CAMERA_FILE)
    target = folder / ROUTE_FILE
    tmp = folder / f".{ROUTE_FILE}.tmp"
    tmp.write_text(json.dumps(route_document(route), indent=1) + "\n", encoding="utf-8")
    os.replace(tmp, target)
    return target


def _fail(folder: Path, why: str) -> InputError:
    return InputError(f"route {folder}: {why}")


#: The largest magnitude of a number in a route: metres and degrees (a route of 100 km, a heading
#: unwrapped over many turns); more is no route's.
MAX_MAGNITUDE = 1e5


def _number(doc: Mapping[str, Any], key: str, folder: Path, what: str) -> float:
    value = doc.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _fail(folder, f"{what}: {key} must be a finite number, got {value!r:.40}")
    if abs(value) > MAX_MAGNITUDE:
        raise _fail(folder, f"{what}: {key} = {value:.3g} is beyond any route (at most 1e5)")
    return float(value)


def _duration(doc: Mapping[str, Any], key: str, folder: Path, what: str) -> float:
    """A time (s) that cannot be negative."""
    value = _number(doc, key, folder, what)
    if value < 0:
        raise _fail(folder, f"{what}: {key} = {value:g} s cannot be negative")
    return value


def _pose(doc: Any, folder: Path, what: str) -> Pose:
    if not isinstance(doc, Mapping):
        raise _fail(folder, f"{what} must be a table with x_m, z_m, phi_deg")
    return Pose(
        _number(doc, "x_m", folder, what),
        _number(doc, "z_m", folder, what),
        math.radians(_number(doc, "phi_deg", folder, what)),
    )


def _array(value: Any, shape: tuple[int, ...], folder: Path, what: str) -> np.ndarray | None:
    if value is None:
        return None
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise _fail(folder, f"{what} must be numbers of shape {shape}") from None
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise _fail(folder, f"{what} must be finite numbers of shape {shape}")
    return arr


def _path(doc: Any, folder: Path, what: str) -> np.ndarray:
    if not isinstance(doc, Mapping):
        raise _fail(folder, f"{what} must be a table of x_m, z_m, phi_rad lists")
    cols = []
    for key in ("x_m", "z_m", "phi_rad"):
        values = doc.get(key)
        if not isinstance(values, list):
            raise _fail(folder, f"{what}.{key} must be a list of numbers")
        try:
            col = np.array(values, dtype=float)
        except (TypeError, ValueError):
            raise _fail(folder, f"{what}.{key} must be a list of numbers") from None
        cols.append(col)
    if len({len(c) for c in cols}) != 1 or len(cols[0]) < 2:
        raise _fail(folder, f"{what}: x_m, z_m and phi_rad must be lists of one length >= 2")
    path = np.column_stack(cols)
    if not np.all(np.isfinite(path)):
        raise _fail(folder, f"{what} holds a number that is not finite")
    if np.max(np.abs(path)) > MAX_MAGNITUDE:
        raise _fail(folder, f"{what} holds a number beyond any route (at most 1e5)")
    return path


def _planes(value: Any, folder: Path, what: str) -> tuple[np.ndarray, ...]:
    if value is None:
        return ()
    if not isinstance(value, list):
        raise _fail(folder, f"{what}.planes must be a list of planes (three numbers each)")
    found = []
    for j, m in enumerate(value):
        arr = _array(m, (3,), folder, f"{what}.planes[{j}]")
        if arr is not None:
            found.append(arr)
    return tuple(found)


def _key(doc: Any, i: int, folder: Path) -> Key:
    what = f"key {i}"
    if not isinstance(doc, Mapping):
        raise _fail(folder, f"{what} must be a table")
    image = doc.get("image")
    if image is not None and (not isinstance(image, str) or not image.strip()):
        raise _fail(folder, f"{what}: image must be a file name or null")
    if isinstance(image, str):
        inside = (folder / image).resolve()
        if folder.resolve() not in inside.parents:
            raise _fail(folder, f"{what}: its image {image} lies outside the route folder")
    truth = doc.get("truth")
    return Key(
        index=i,
        pose=_pose(doc.get("pose"), folder, f"{what}.pose"),
        s_m=_number(doc, "s_m", folder, what),
        image=image,
        planes=_planes(doc.get("planes"), folder, what),
        H_from_previous=_array(doc.get("H_from_previous"), (3, 3), folder, f"{what}.H"),
        reason=str(doc.get("reason", "")),
        truth=None if truth is None else _pose(truth, folder, f"{what}.truth"),
    )


def read_route(folder: Path | str, *, images: bool = True) -> Route:
    """Read a route folder, checking everything before a wheel turns.

    A key whose image is missing or unreadable is left out with a warning
    (:class:`~hbvs.core.errors.HbvsWarning`); the route is refused when no key is left.

    Parameters
    ----------
    folder : path
        The route folder.
    images : bool
        Check that each key's image can be read.

    Raises
    ------
    InputError
        No such folder, no or a damaged ``route.json``, another format or version, no keys,
        no readable key, a missing or unreadable calibration.
    """
    folder = Path(folder)
    if not folder.exists():
        raise InputError(f"route {folder} does not exist: teach one first (hbvs teach)")
    if not folder.is_dir():
        raise InputError(f"route {folder} is a file: a route is a folder made by hbvs teach")
    path = folder / ROUTE_FILE
    if path.exists() and not path.is_file():
        raise _fail(folder, f"its {ROUTE_FILE} is not a file: teach the route again")
    if not path.is_file():
        raise _fail(folder, f"no {ROUTE_FILE} in it: is it a route folder made by hbvs teach?")
    if path.stat().st_size > MAX_ROUTE_BYTES:
        raise _fail(folder, f"{ROUTE_FILE} is over {MAX_ROUTE_BYTES >> 20} MB: not a route")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _fail(folder, f"{ROUTE_FILE} is damaged ({exc}): teach the route again") from None
    if not isinstance(doc, Mapping) or doc.get("format") != FORMAT:
        raise _fail(folder, f"{ROUTE_FILE} is not an hbvs route (format {FORMAT!r})")
    if doc.get("version") != VERSION:
        raise _fail(
            folder, f"route format version {doc.get('version')!r}; this hbvs reads {VERSION}"
        )
    raw_keys = doc.get("keys")
    if not isinstance(raw_keys, list) or not raw_keys:
        raise _fail(folder, "it has no keys: teach a route that moves")
    keys = [_key(k, i, folder) for i, k in enumerate(raw_keys)]
    camera = load_camera(folder / CAMERA_FILE)
    skipped: list[str] = []
    if images:
        kept = []
        for key in keys:
            problem = _image_problem(folder, key, camera)
            if problem:
                skipped.append(f"key {key.index}: {problem}")
                warnings.warn(
                    f"route {folder}: key {key.index} left out ({problem})",
                    HbvsWarning,
                    stacklevel=2,
                )
            else:
                kept.append(key)
        keys = kept
        if not keys:
            raise _fail(folder, "none of its key images can be read: teach the route again")
    truth = doc.get("path_truth")
    return Route(
        keys=tuple(keys),
        path=_path(doc.get("path"), folder, "path"),
        camera=camera,
        source=dict(doc.get("source") or {}),
        teach_time_s=_duration(doc, "teach_time_s", folder, ROUTE_FILE),
        path_truth=None if truth is None else _path(truth, folder, "path_truth"),
        folder=folder,
        skipped=tuple(skipped),
    )


def _image_problem(folder: Path, key: Key, camera: Camera) -> str:
    if key.image is None:
        return ""
    try:
        image = read_image(folder / key.image, grey=True)
    except InputError as exc:
        return str(exc)
    if image.shape[:2] != (camera.height, camera.width):
        return (
            f"its image is {image.shape[1]}x{image.shape[0]}, the route's camera "
            f"{camera.width}x{camera.height}"
        )
    return ""
