"""The motion of a robot someone else drives, heard as it goes: its commands or its odometry.

Teaching a route while a ROS 2 teleop (or any other driver) drives the robot, hbvs commands
nothing: it hears the commands on the robot's command topic, or the robot driver's odometry,
and places each frame by the motion since the teaching began, in the route's frame (the camera
frame at the first pose asked for: ``x`` right, ``z`` forward, ``phi`` counter-clockwise seen
from above), as :mod:`hbvs.route.recorded` does for a recording. Messages arrive from another
thread (the middleware's); times are ``time.monotonic()`` seconds, the loop's clock.

- ``"commands"``: ``(v, w)`` as the robot was told, each held until the next and for at most
  ``hold_s`` (robot drivers stop when commands stop), integrated as a unicycle.
- ``"odometry"``: poses in ROS's axes (``x`` forward, ``y`` left, yaw counter-clockwise), the
  latest one heard, with the twist it carries.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from hbvs.core.geometry import Pose, wrap_angle
from hbvs.route.recorded import CommandTrack, from_origin, ros_to_route

#: Kinds of motion a listener hears.
KINDS = ("commands", "odometry")
#: Below these the robot stands still: m/s and rad/s.
STILL_V, STILL_W = 1e-3, 1e-2


class HeardMotion:
    """Commands or odometry poses as they arrive, and the pose they give.

    Parameters
    ----------
    kind : {"commands", "odometry"}
        What is heard.
    hold_s : float, optional
        Commands: how long one moves the robot without a next, seconds.
    """

    def __init__(self, kind: str, hold_s: float = 1.0) -> None:
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
        self.kind = kind
        self.hold_s = hold_s
        self._lock = threading.Lock()
        self._commands: list[tuple[float, float, float]] = []  # arrived, not yet integrated
        self._track: CommandTrack | None = None
        self._last: tuple[float, float, float] | None = None  # time, v, w of the last message
        self._odometry: tuple[float, float, float] | None = None  # x, y, yaw (raw) of the last
        self._yaw_unwrapped = 0.0
        self._origin: Pose | None = None
        self.heard = 0
        #: ``time.monotonic()`` of the last message saying the robot moves (``None``: never).
        self.moved_s: float | None = None
        self._stopped_s: float | None = None

    def command(self, t: float, v: float, w: float) -> None:
        """A command heard at ``t`` (s): forward speed ``v`` (m/s), turn rate ``w`` (rad/s)."""
        if not (math.isfinite(v) and math.isfinite(w)):
            return  # not a command any robot carries out
        with self._lock:
            self._commands.append((t, v, w))
            self._heard(t, v, w)

    def odometry(self, t: float, x: float, y: float, yaw: float, v: float, w: float) -> None:
        """An odometry pose heard at ``t`` (s): ``x, y`` (m) and ``yaw`` (rad) in ROS's axes,
        with its twist ``v`` (m/s) and ``w`` (rad/s).
        """
        if not all(math.isfinite(a) for a in (x, y, yaw, v, w)):
            return
        with self._lock:
            if self._odometry is None:
                self._yaw_unwrapped = yaw
            else:
                self._yaw_unwrapped += float(wrap_angle(yaw - self._odometry[2]))
            self._odometry = (x, y, yaw)
            self._heard(t, v, w)

    def _heard(self, t: float, v: float, w: float) -> None:
        self.heard += 1
        self._last = (t, v, w)
        if abs(v) >= STILL_V or abs(w) >= STILL_W:
            self.moved_s, self._stopped_s = t, None
        elif self.moved_s is not None and self._stopped_s is None:
            self._stopped_s = t  # the first message saying it stands

    def moving(self, now: float) -> tuple[float, float]:
        """The motion heard last (m/s, rad/s): zero once it is older than ``hold_s``."""
        with self._lock:
            last = self._last
        if last is None or now - last[0] > self.hold_s:
            return 0.0, 0.0
        return last[1], last[2]

    def still_for(self, now: float) -> float | None:
        """Seconds the robot has stood still since it last moved (``0`` while it moves;
        ``None``: it never moved). It stands from the first message saying so, or, when none
        came, from ``hold_s`` after the last motion heard (a driver stops then).
        """
        if self.moved_s is None:
            return None
        v, w = self.moving(now)
        if abs(v) >= STILL_V or abs(w) >= STILL_W:
            return 0.0
        with self._lock:
            since = self._stopped_s if self._stopped_s is not None else self.moved_s + self.hold_s
        return max(0.0, now - since)

    def pose(self, now: float) -> Pose | None:
        """The pose at ``now`` in the route's frame (the first pose given is its origin;
        heading unwrapped along the drive); ``None`` before anything was heard.
        """
        with self._lock:
            if self.kind == "odometry":
                if self._odometry is None:
                    return None
                x, y, _ = self._odometry
                here = ros_to_route(x, y, self._yaw_unwrapped)
                if self._origin is None:
                    self._origin = here
                return from_origin(self._origin, here)
            arrived, self._commands = self._commands, []
            if arrived:
                t, v, w = (np.array(c, dtype=float) for c in zip(*arrived, strict=True))
                if self._track is None:
                    self._track = CommandTrack(t, v, w, self.hold_s)
                else:
                    self._track.extend(t, v, w)
            if self._track is None:
                return None
            return self._track.at(now)
