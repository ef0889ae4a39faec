"""The odometry of a recorded drive, at its frames' times: from poses, or from commands.

A route taught from a recording (``hbvs teach --from``) places each frame by the robot's motion
since the first frame, in the route's frame (the camera frame at the first frame: ``x`` right,
``z`` forward, ``phi`` counter-clockwise seen from above; the camera sits on the robot's axle
centre, as in hbvs's unicycle). Two kinds of record give it:

- :class:`PoseTrack`: odometry poses in ROS's axes (``x`` forward, ``y`` left, yaw
  counter-clockwise), interpolated at each frame's time;
- :class:`CommandTrack`: the commands ``(v, w)`` the wheels carried out (or were sent), each held
  until the next, for at most ``hold_s``, integrated as a unicycle.

Both give the heading unwrapped along the drive, as a route's path keeps it.
"""

from __future__ import annotations

import math

import numpy as np

from hbvs.core.errors import InputError
from hbvs.core.geometry import Pose
from hbvs.core.unicycle import integrate_unicycle


def ros_to_route(x: float, y: float, yaw: float) -> Pose:
    """A planar pose in ROS's axes (``x`` forward, ``y`` left, yaw counter-clockwise) in hbvs's
    (``x`` right, ``z`` forward, ``phi`` counter-clockwise): ``(-y, x, yaw)``.
    """
    return Pose(-y, x, yaw)


def from_origin(origin: Pose, here: Pose) -> Pose:
    """``here`` in the frame of ``origin`` (both in one frame), the heading difference left
    unwrapped (a route's path keeps turns of more than half a circle).
    """
    dx, dz = here.x - origin.x, here.z - origin.z
    c, s = math.cos(origin.phi), math.sin(origin.phi)
    return Pose(c * dx + s * dz, -s * dx + c * dz, here.phi - origin.phi)


class PoseTrack:
    """Odometry poses interpolated at any time within their span.

    Parameters
    ----------
    t_s : array_like
        Times of the poses, seconds, increasing.
    xy_yaw : array_like
        ``(N, 3)``: ``x, y`` (m) and yaw (rad) in ROS's axes.
    """

    def __init__(self, t_s: np.ndarray, xy_yaw: np.ndarray) -> None:
        self.t = np.asarray(t_s, dtype=float)
        values = np.asarray(xy_yaw, dtype=float)
        if self.t.ndim != 1 or len(self.t) < 2 or values.shape != (len(self.t), 3):
            raise InputError("odometry needs two poses or more, each x, y and yaw")
        self.xy = values[:, :2]
        self.yaw = np.unwrap(values[:, 2])
        self.origin: Pose | None = None

    def covers(self, t: float) -> bool:
        """Whether ``t`` lies within the poses' span."""
        return bool(self.t[0] <= t <= self.t[-1])

    def at(self, t: float) -> Pose:
        """The pose at ``t`` in the route's frame (the first pose asked for is its origin)."""
        x = float(np.interp(t, self.t, self.xy[:, 0]))
        y = float(np.interp(t, self.t, self.xy[:, 1]))
        yaw = float(np.interp(t, self.t, self.yaw))
        here = ros_to_route(x, y, yaw)
        if self.origin is None:
            self.origin = here
        return from_origin(self.origin, here)


class CommandTrack:
    """The pose reached by integrating commands, at increasing times.

    Parameters
    ----------
    t_s : array_like
        Times of the commands, seconds, increasing.
    v, w : array_like
        Forward speed (m/s) and turn rate (rad/s) of each command.
    hold_s : float
        A command moves the robot until the next, or for this long at most (robot drivers stop
        when no command came for a while).
    """

    def __init__(self, t_s: np.ndarray, v: np.ndarray, w: np.ndarray, hold_s: float = 1.0) -> None:
        self.t = np.asarray(t_s, dtype=float)
        self.v = np.asarray(v, dtype=float)
        self.w = np.asarray(w, dtype=float)
        if self.t.ndim != 1 or len(self.t) == 0 or self.v.shape != self.t.shape:
            raise InputError("commands need one time, v and w each")
        if self.w.shape != self.t.shape:
            raise InputError("commands need one time, v and w each")
        self.hold_s = hold_s
        self._pose = Pose(0.0, 0.0, 0.0)
        self._now: float | None = None
        self._j = -1

    def extend(self, t_s: np.ndarray, v: np.ndarray, w: np.ndarray) -> None:
        """Commands given later (a live drive's), at times after the ones held."""
        t_s, v, w = (np.asarray(a, dtype=float) for a in (t_s, v, w))
        if t_s.ndim != 1 or v.shape != t_s.shape or w.shape != t_s.shape:
            raise InputError("commands need one time, v and w each")
        self.t = np.concatenate([self.t, t_s])
        self.v = np.concatenate([self.v, v])
        self.w = np.concatenate([self.w, w])

    def covers(self, t: float) -> bool:
        """Whether a command was given at or before ``t``."""
        return bool(t >= self.t[0])

    def _drive(self, until: float) -> None:
        """Carry the pose on from ``self._now`` to ``until`` under command ``self._j``."""
        assert self._now is not None
        if self._j >= 0:
            end = min(until, self.t[self._j] + self.hold_s)
            dt = end - self._now
            if dt > 0:
                v, w = float(self.v[self._j]), float(self.w[self._j])
                moved = integrate_unicycle(self._pose, v, w, dt)
                self._pose = Pose(moved.x, moved.z, self._pose.phi + w * dt)
        self._now = max(self._now, until)

    def at(self, t: float) -> Pose:
        """The pose at ``t`` (at or after the last time asked) in the route's frame: the first
        time asked for is its origin.
        """
        if self._now is None:
            self._now = t
            self._j = int(np.searchsorted(self.t, t, side="right")) - 1
            return self._pose
        if t < self._now:
            raise ValueError("commands are integrated forward in time only")
        while self._j + 1 < len(self.t) and self.t[self._j + 1] <= t:
            self._drive(float(self.t[self._j + 1]))
            self._j += 1
        self._drive(t)
        return self._pose
