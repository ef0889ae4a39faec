"""The robot a ``--robot`` spec names: serial e-puck, e-puck2 over WiFi, dry run, ROS 2."""

from __future__ import annotations

from typing import Any

from hbvs.core.errors import RobotError
from hbvs.robot.diffdrive import DiffDrive

#: What ``--robot`` accepts, for messages and help texts.
ROBOT_SPECS = "epuck:PORT, epuck2:HOST[:PORT], dry-run or ros2[:TOPIC]"


def open_robot(spec: str, protocol: str, baud: int, robot: DiffDrive) -> tuple[Any, Any]:
    """A drive from a robot spec: ``epuck:PORT`` (serial), ``epuck2:HOST[:PORT]`` (e-puck2 over
    WiFi, port 1000 by default), ``dry-run`` or ``ros2[:TOPIC]``.

    ``protocol`` and ``baud`` concern the serial link only. The e-puck2 link always uses the
    e-puck2's wheel limit (1100 steps/s) with ``robot``'s geometry.

    Returns the drive and the e-puck link (serial or WiFi; ``None`` for other robots), which
    ``--camera epuck`` reads frames from.
    """
    if spec == "dry-run":
        from hbvs.robot.dryrun import DryRunDrive

        return DryRunDrive(robot), None
    kind, _, arg = spec.partition(":")
    if kind == "epuck" and arg:
        from hbvs.robot.epuck import EpuckDrive, EpuckLink

        link = EpuckLink(arg, protocol, baud, max_steps=int(robot.max_steps_per_s))  # type: ignore[arg-type]
        return EpuckDrive(link, robot), link
    if kind == "epuck2" and arg:
        import dataclasses

        from hbvs.robot.epuck2 import Epuck2Drive, Epuck2Link
        from hbvs.robot.epuck2_packets import MAX_STEPS, parse_address

        link2 = Epuck2Link(*parse_address(arg))
        return Epuck2Drive(link2, dataclasses.replace(robot, max_steps_per_s=MAX_STEPS)), link2
    if kind == "ros2":
        from hbvs.robot.ros2 import Ros2Drive

        return Ros2Drive(arg or "/cmd_vel", robot), None
    raise RobotError(f"unknown robot {spec!r}: use {ROBOT_SPECS}")
