"""The unicycle motion model (4.3), integrated exactly over a sample period (pure geometry:
the robots, the simulator and the controllers' predictions all move by it).
"""

from __future__ import annotations

import math

from hbvs.core.geometry import Pose, wrap_angle


def _sinc(u: float) -> float:
    """``sin(u) / u``, with its series near zero."""
    if abs(u) < 1e-4:
        return 1.0 - u * u / 6.0
    return math.sin(u) / u


def integrate_unicycle(pose: Pose, v: float, w: float, dt: float) -> Pose:
    """Pose after driving at constant ``(v, w)`` for ``dt`` seconds (exact arc, not Euler).

    Model (4.3): ``xdot = -sin(phi) v``, ``zdot = cos(phi) v``, ``phidot = w``. With constant
    inputs the path is a circular arc (a line when ``w = 0``); the displacement is its chord,
    of length ``v dt sinc(w dt / 2)`` along the mean heading ``phi + w dt / 2``.

    Parameters
    ----------
    pose : Pose
        Start pose (metres, radians).
    v : float
        Linear velocity along the optical axis, m/s (positive forward).
    w : float
        Angular velocity, rad/s (positive counter-clockwise seen from above).
    dt : float
        Duration, seconds (non-negative).

    Returns
    -------
    Pose
        End pose, heading wrapped to ``[-pi, pi)``.
    """
    turn = w * dt
    chord = v * dt * _sinc(turn / 2.0)
    mid = pose.phi + turn / 2.0
    return Pose(
        pose.x - chord * math.sin(mid),
        pose.z + chord * math.cos(mid),
        float(wrap_angle(pose.phi + turn)),
    )
