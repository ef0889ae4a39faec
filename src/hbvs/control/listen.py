"""Someone else drives: the command is what the robot is heard doing (a ROS 2 teleop, a
joystick), and the drive is over once it has stood still long enough after moving.

The loop logs the heard motion as its command; the drive that carries it out
(:class:`~hbvs.robot.listening.ListeningDrive`) publishes nothing, since the robot already
has its driver.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, Protocol

from hbvs.control.base import Command, Status
from hbvs.core.measurement import Measurement


class Heard(Protocol):
    """What is heard of the robot's motion (:class:`~hbvs.route.heard.HeardMotion`)."""

    kind: str
    heard: int

    def moving(self, now: float) -> tuple[float, float]:
        """The motion heard last, m/s and rad/s."""
        ...

    def still_for(self, now: float) -> float | None:
        """Seconds standing still since it last moved; ``None``: it never moved."""
        ...


class ListenDriver:
    """The motion heard, as the loop's command (see the module docstring).

    Parameters
    ----------
    motion : Heard
        What is heard (:class:`~hbvs.route.heard.HeardMotion`).
    still_s : float
        Standing still this long after moving ends the drive (``converged``), seconds.
    clock : callable, optional
        ``time.monotonic``: the clock of the heard messages.
    """

    name = "listen"
    telemetry_fields = ("heard_v", "heard_w")

    def __init__(
        self, motion: Heard, still_s: float, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.motion = motion
        self.still_s = still_s
        self.clock = clock
        self.done = False

    def reset(self) -> None:
        """Nothing heard yet counts as the drive's end."""
        self.done = False

    def update(self, measurement: Measurement) -> Command:
        """The motion heard now; the end once the robot stood still ``still_s`` after moving."""
        now = self.clock()
        still = self.motion.still_for(now)
        if still is not None and still >= self.still_s:
            self.done = True
        if self.done:
            return Command.stop(
                Status.CONVERGED, f"the drive is over: standing still for {self.still_s:g} s"
            )
        v, w = self.motion.moving(now)
        message = "" if (v or w) else "waiting for the robot to move"
        # standing is part of being driven: running, so that no loss timer ends it
        return Command(v, w, Status.RUNNING, message, {"heard_v": v, "heard_w": w})

    def summary_state(self) -> dict[str, Any]:
        """How many messages were heard."""
        return {"messages_heard": self.motion.heard, "heard": self.motion.kind}
