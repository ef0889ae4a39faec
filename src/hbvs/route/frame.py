"""The route's frame for recordings: where a route run's bag and Rerun file put its poses.

A route's poses (``route.json``: the keys, the taught path) are the taught odometry's: the
camera frame at the taught start (``x`` right, ``z`` forward, ``phi`` counter-clockwise seen
from above). A repeat's estimate is the follower's pose in that frame (its telemetry
``x_route_m``, ``z_route_m``, ``phi_route_deg``); a teaching's is its odometry. In simulation the
true pose (the arena's frame) is moved into it through the taught start's true pose.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from hbvs.core.geometry import Pose
from hbvs.route.geometry import relative_pose
from hbvs.runtime.step import MapFrame, Step

#: The frame's id in bags: optical axes at the taught start.
ROUTE_FRAME = "route_optical_frame"
#: The follower's telemetry fields that hold its pose in the route's frame (m, m, deg).
POSE_FIELDS = ("x_route_m", "z_route_m", "phi_route_deg")


def pose_from_telemetry(telemetry: Mapping[str, float]) -> Pose | None:
    """The route pose a command's telemetry carries (:data:`POSE_FIELDS`), or ``None``."""
    try:
        x, z, phi_deg = (float(telemetry[name]) for name in POSE_FIELDS)
    except KeyError:
        return None
    if not all(map(math.isfinite, (x, z, phi_deg))):
        return None
    return Pose(x, z, math.radians(phi_deg))


def _into(origin: Pose | None) -> Callable[[Pose], Pose]:
    if origin is None:
        return lambda pose: pose
    return lambda pose: relative_pose(origin, pose)


def repeat_frame(path: np.ndarray, origin: Pose | None) -> MapFrame:
    """The frame of a repeat: the estimate the follower's telemetry carries.

    Parameters
    ----------
    path : numpy.ndarray
        The taught path, ``(N, 3)`` of ``x, z, phi`` in the route's frame (metres, radians).
    origin : Pose or None
        In simulation, the taught start's true pose (the arena's frame); ``None`` on a robot.
    """

    def estimate(step: Step) -> Pose | None:
        return pose_from_telemetry(step.command.telemetry)

    lines = (np.asarray(path, dtype=float)[:, :2],) if len(path) >= 2 else ()
    return MapFrame(ROUTE_FRAME, estimate, _into(origin), lines)


def teach_frame(odometry: Callable[[], Pose | None], origin: Pose | None) -> MapFrame:
    """The frame of a teaching: the estimate is the odometry at the step (``odometry()``, the
    teacher's, in the route's frame; the teacher sees each step before the recorders do);
    ``origin`` as in :func:`repeat_frame`.
    """

    def estimate(step: Step) -> Pose | None:
        return odometry()

    return MapFrame(ROUTE_FRAME, estimate, _into(origin))
