"""What a Rerun recording draws, as plain numbers: paths kept short, outlines, the wall.

Pure functions and one small class, with no Rerun in them (:mod:`hbvs.record.rerun_log`
logs what they compute). The map is seen from above: ``(x, -z)`` metres, so that the target's
forward axis points up in Rerun's 2-D views, whose y axis points down.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from hbvs.control.base import Command, Status
from hbvs.control.search import MODE_CODES
from hbvs.control.telemetry import PHASE_CODES
from hbvs.core.camera import Camera
from hbvs.core.geometry import plane_normal

#: Most points a path's polyline holds (older stretches are thinned beyond it).
MAX_PATH_POINTS = 512
#: Samples per side of the target's outline when the lens distorts (straight lines bend).
OUTLINE_SAMPLES = 16
#: Length of the pose arrows in the map, metres.
ARROW_M = 0.04
#: Colours (RGB) of what is drawn.
COLOURS = {
    "inlier": (0, 200, 0),
    "outline": (0, 120, 255),
    "frame": (110, 110, 110),
    "true": (0, 170, 0),
    "estimated": (255, 140, 0),
    "wall": (150, 150, 150),
    "target": (0, 120, 255),
    "reference": (160, 160, 160),
}
#: The status log's level of each controller status.
LEVELS = {
    Status.RUNNING: "INFO",
    Status.HOLD: "WARN",
    Status.CONVERGED: "INFO",
    Status.AT_TARGET: "INFO",
    Status.FAILED: "ERROR",
    Status.LOST: "ERROR",
}


class Trail:
    """A path seen from above, kept to at most ``most`` points.

    Every ``stride``-th point is kept; when ``most`` are kept, every other one is dropped and
    the stride doubles. The polyline drawn is the kept points and the newest one.
    """

    def __init__(self, most: int = MAX_PATH_POINTS) -> None:
        self.most = max(4, int(most))
        self.kept: list[tuple[float, float]] = []
        self.stride = 1
        self.count = 0

    def add(self, x: float, y: float) -> np.ndarray:
        """Add a point; returns the polyline to draw, N x 2."""
        newest = (x, y)
        if self.count % self.stride == 0:
            self.kept.append(newest)
            if len(self.kept) >= self.most:
                self.kept = self.kept[::2]
                self.stride *= 2
        self.count += 1
        if self.kept[-1] == newest:
            return np.array(self.kept)
        return np.array([*self.kept, newest])


def border(width: int, height: int, per_side: int = 1) -> np.ndarray:
    """The border of a ``width`` x ``height`` image, closed, ``4 per_side + 1`` x 2 pixels."""
    w, h = width - 1.0, height - 1.0
    corners = np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h], [0.0, 0.0]])
    s = np.linspace(0.0, 1.0, per_side, endpoint=False)[:, None]
    sides = [a + s * (b - a) for a, b in itertools.pairwise(corners)]
    return np.vstack([*sides, corners[:1]])


def target_outline(
    size: tuple[int, int], camera: Camera, H_pixels: np.ndarray
) -> np.ndarray | None:
    """The target image's border in the current image, N x 2 pixels, as the camera shows it.

    ``H_pixels`` maps undistorted target pixels to undistorted current ones; with a distorting
    lens the border is sampled densely, undistorted, mapped and distorted again. ``None`` when
    part of it maps behind the camera.
    """
    distorted = camera.has_distortion
    pts = border(*size, OUTLINE_SAMPLES if distorted else 1)
    if distorted:
        pts = camera.undistort_points(pts)
    mapped = np.column_stack([pts, np.ones(len(pts))]) @ np.asarray(H_pixels, float).T
    if not np.all(mapped[:, 2] > 1e-9):
        return None
    out = mapped[:, :2] / mapped[:, 2:]
    if distorted:
        out = camera.distort_points(out)
    limit = 10.0 * max(camera.width, camera.height)
    return np.clip(out, -limit, limit)


def wall_ends(distance_m: float, tilt_deg: float, width_m: float) -> np.ndarray:
    """The wall's two ends seen from above, ``[[x, z], [x, z]]`` metres."""
    n = plane_normal(math.radians(tilt_deg))
    centre = np.array([0.0, distance_m / n[2]])
    along = np.array([n[2], -n[0]])
    return np.array([centre - 0.5 * width_m * along, centre + 0.5 * width_m * along])


def screen(x: float, z: float) -> tuple[float, float]:
    """A point of the map, ``(x, -z)``: forward is up on the screen."""
    return (float(x), -float(z))


def heading_vector(phi: float, length: float = ARROW_M) -> tuple[float, float]:
    """The optical axis of heading ``phi`` (radians, counter-clockwise) on the screen."""
    return screen(-length * math.sin(phi), length * math.cos(phi))


def status_text(command: Command) -> str:
    """One line for the status log: status, phase and search mode, message."""
    parts = [command.status.value]
    for key, table in (("phase", PHASE_CODES), ("search", MODE_CODES)):
        member = table.member(command.telemetry.get(key))
        if member is not None:
            parts.append(f"{key} {member.value}")
    text = ", ".join(parts)
    return f"{text}: {command.message}" if command.message else text


def finite(value: Any) -> bool:
    """Whether ``value`` is a number other than ``nan`` and infinities (``None``: no)."""
    return value is not None and math.isfinite(float(value))


def inlier_mask(estimate: Any) -> np.ndarray | None:
    """The inlier mask of an estimate whose fit and matches agree, else ``None``."""
    fit = getattr(estimate, "fit", None)
    matches = getattr(estimate, "matches", None)
    if fit is None or matches is None:
        return None
    mask = np.asarray(fit.inliers, bool).ravel()
    return mask if len(mask) == len(matches) else None
