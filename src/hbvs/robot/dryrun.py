"""A drive that moves nothing: it records (and can print) what it would send."""

from __future__ import annotations

from hbvs.core.geometry import Pose
from hbvs.core.lifetime import Stopping
from hbvs.robot.diffdrive import DiffDrive


class DryRunDrive(Stopping):
    """A drive that only records (and optionally prints) what it would send.

    Parameters
    ----------
    robot : DiffDrive
        Geometry, for the wheel-speed conversion and the limit.
    echo : bool
        Print each command.
    """

    def __init__(self, robot: DiffDrive | None = None, echo: bool = False) -> None:
        self.robot = robot or DiffDrive()
        self.echo = echo
        self.commands: list[tuple[float, float]] = []
        self.stops = 0

    def limit(self, v: float, w: float) -> tuple[float, float]:
        """The command the wheels could carry out."""
        return self.robot.limit(v, w)

    def apply(self, v: float, w: float, dt: float) -> tuple[float, float]:
        """Record a command; returns it (nothing moves, nothing rounds it)."""
        self.commands.append((v, w))
        if self.echo:
            left, right = self.robot.to_steps(v, w)
            print(
                f"dry-run: v {v:+.4f} m/s, w {w:+.4f} rad/s -> "
                f"wheels {left:+.0f}, {right:+.0f} steps/s"
            )
        return v, w

    def stop(self) -> None:
        """Record a stop."""
        self.stops += 1

    def truth(self) -> Pose | None:
        """No ground truth."""
        return None
