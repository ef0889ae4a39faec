"""Robot side: the unicycle model, differential-drive geometry and limits, drives."""

from hbvs.robot.diffdrive import DiffDrive
from hbvs.robot.unicycle import integrate_unicycle

__all__ = ["DiffDrive", "integrate_unicycle"]
