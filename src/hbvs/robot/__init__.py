"""Robot side: differential-drive geometry and limits, drives, and the robots' links."""

from hbvs.robot.diffdrive import DiffDrive

__all__ = ["DiffDrive"]
