"""A drive that carries nothing out: the robot has another driver (a teleop) and hbvs listens.

:class:`ListeningDrive` stands in for the robot's drive in the loop while a route is taught by
listening (``hbvs teach --listen``): :meth:`ListeningDrive.apply` publishes nothing and returns
the motion heard (the loop's command, see :class:`~hbvs.control.listen.ListenDriver`), so the
log and bags hold what the robot did; stopping goes to the real drive, which publishes one zero
command when the teaching ends, however it ends. It says it commands nothing (``commands``), so
the loop's watchdog does not stop the robot under its teleop when hbvs's own loop stalls.
"""

from __future__ import annotations

import math
from typing import Any

from hbvs.core.geometry import Pose
from hbvs.core.lifetime import Stopping


class ListeningDrive(Stopping):
    """The loop's drive while listening.

    Parameters
    ----------
    drive : Stopping
        The robot's own drive (a :class:`~hbvs.robot.ros2.Ros2Drive`): its limits, its stop.
    """

    #: hbvs publishes no motion: the watchdog leaves the teleop's robot alone (see the loop's
    #: :class:`~hbvs.runtime.loop.Drive`).
    commands = False

    def __init__(self, drive: Any) -> None:
        self.drive = drive

    def limit(self, v: float, w: float) -> tuple[float, float]:
        """The heard motion as it is: hbvs does not command it (a faster robot is its driver's)."""
        return (v, w) if math.isfinite(v) and math.isfinite(w) else (0.0, 0.0)

    def apply(self, v: float, w: float, dt: float) -> tuple[float, float]:
        """Nothing is published: returns the motion heard, m/s and rad/s."""
        return float(v), float(w)

    def stop(self) -> None:
        """The robot's drive stops it (one zero command)."""
        self.drive.stop()

    def truth(self) -> Pose | None:
        """No ground truth."""
        return None
