"""The shipped route shapes: lines and arcs from a start pose, in the arena's frame.

Each shape is a list of pieces, ``("line", length_m)`` or ``("arc", radius_m, turn_deg)`` (a
positive turn is to the left), driven from a start pose; :func:`shape_path` samples it into
poses. All shapes fit the default arena (``[route.arena]``) with at least 0.3 m to every wall,
so that the camera always sees a wall it can register to.

- ``straight``: 0.9 m ahead.
- ``l``: 0.5 m, a quarter turn left on a 0.2 m radius, 0.4 m.
- ``s``: 0.2 m, 50 degrees left then 50 degrees right on 0.3 m radii, 0.3 m.
- ``loop``: a rounded rectangle (0.5 m by 0.3 m sides, 0.2 m corner radii), driven twice.
- ``eight``: a circle of 0.3 m radius to the left, then one to the right: it crosses itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hbvs.core.errors import ConfigError
from hbvs.core.geometry import Pose
from hbvs.core.unicycle import integrate_unicycle

Piece = tuple[str, float] | tuple[str, float, float]

_LOOP: list[Piece] = [
    ("line", 0.5),
    ("arc", 0.2, 90.0),
    ("line", 0.3),
    ("arc", 0.2, 90.0),
    ("line", 0.5),
    ("arc", 0.2, 90.0),
    ("line", 0.3),
    ("arc", 0.2, 90.0),
]

#: The shapes by name: start pose (arena frame, metres and radians) and pieces.
SHAPES: dict[str, tuple[Pose, list[Piece]]] = {
    "straight": (Pose(0.0, -0.7, 0.0), [("line", 0.9)]),
    "l": (Pose(0.0, -0.7, 0.0), [("line", 0.5), ("arc", 0.2, 90.0), ("line", 0.4)]),
    "s": (
        Pose(0.0, -0.7, 0.0),
        [("line", 0.2), ("arc", 0.3, 50.0), ("arc", 0.3, -50.0), ("line", 0.3)],
    ),
    "loop": (Pose(0.2, -0.7, 0.0), _LOOP + _LOOP),
    "eight": (Pose(0.0, -0.3, 0.0), [("arc", 0.3, 360.0), ("arc", 0.3, -360.0)]),
}


@dataclass(frozen=True)
class RoutePath:
    """A dense path: poses every few millimetres and their arc lengths.

    Attributes
    ----------
    poses : numpy.ndarray
        N x 3: ``x`` (m), ``z`` (m), ``phi`` (rad, unwrapped), arena frame.
    s : numpy.ndarray
        Arc length at each pose, metres (from 0).
    """

    poses: np.ndarray
    s: np.ndarray

    @property
    def length_m(self) -> float:
        """Total length, metres."""
        return float(self.s[-1])

    @property
    def xz(self) -> np.ndarray:
        """The positions, N x 2 metres."""
        return self.poses[:, :2]

    def pose(self, k: int) -> Pose:
        """Pose ``k``."""
        x, z, phi = self.poses[k]
        return Pose(float(x), float(z), float(phi))


def shape_names() -> tuple[str, ...]:
    """The shipped shapes' names."""
    return tuple(SHAPES)


def shape_path(name: str, step_m: float = 0.005) -> RoutePath:
    """The shape ``name`` sampled every ``step_m`` metres (arcs at the same arc length).

    Raises
    ------
    ConfigError
        No such shape.
    """
    if name not in SHAPES:
        raise ConfigError(f"no route shape {name!r}: choose one of {', '.join(SHAPES)}")
    start, pieces = SHAPES[name]
    poses = [start]
    for piece in pieces:
        if piece[0] == "line":
            length, w_per_m = float(piece[1]), 0.0
        else:
            radius, turn = float(piece[1]), math.radians(float(piece[2]))  # type: ignore[misc]
            length, w_per_m = radius * abs(turn), math.copysign(1.0 / radius, turn)
        n = max(1, int(math.ceil(length / step_m)))
        ds = length / n
        pose = poses[-1]
        for _ in range(n):
            # unwrapped heading: integrate_unicycle wraps it, so add the turn by hand
            moved = integrate_unicycle(Pose(pose.x, pose.z, pose.phi), 1.0, w_per_m, ds)
            pose = Pose(moved.x, moved.z, pose.phi + w_per_m * ds)
            poses.append(pose)
    arr = np.array([[p.x, p.z, p.phi] for p in poses])
    steps = np.linalg.norm(np.diff(arr[:, :2], axis=0), axis=1)
    return RoutePath(arr, np.concatenate([[0.0], np.cumsum(steps)]))
