"""The robot options of ``run`` and ``drive``, and what they name: the robot model, ROS 2."""

from __future__ import annotations

import argparse
from typing import Any

from hbvs.cli.args import positive


def robot_options(p: argparse.ArgumentParser, required: bool = True) -> None:
    """``--robot``, ``--protocol``, ``--baud``, ``--epuck2`` and the ROS 2 topic flags."""
    from hbvs.robot.ros2_topics import PRESETS

    p.add_argument(
        "--robot",
        required=required,
        help="epuck:PORT, epuck2:HOST[:PORT], dry-run or ros2[:TOPIC]",
    )
    p.add_argument("--protocol", choices=["ascii", "binary"], default="ascii")
    p.add_argument("--baud", type=positive(int, most=4_000_000), default=115200)
    p.add_argument("--epuck2", action="store_true", help="e-puck2 limits (1100 steps/s)")
    p.add_argument("--ros2-preset", choices=list(PRESETS), help="the topics of a ROS 2 setup")
    p.add_argument("--ros2-namespace", default="", metavar="NS", help="for relative topics")


def ros2_camera_options(p: argparse.ArgumentParser) -> None:
    """``--ros2-camera-info``, ``--ros2-wait``: where a ROS 2 camera's calibration comes from."""
    p.add_argument("--ros2-camera-info", metavar="TOPIC", help="default: beside the images")
    p.add_argument("--ros2-wait", type=positive(float, most=600), default=10.0, metavar="SECONDS")


def ros2_options(args: argparse.Namespace) -> Any:
    """The :class:`~hbvs.robot.ros2_topics.Ros2Options` the ROS 2 flags name."""
    from hbvs.robot.ros2_topics import Ros2Options

    return Ros2Options(
        args.ros2_preset,
        args.ros2_namespace,
        getattr(args, "ros2_camera_info", None),
        getattr(args, "ros2_wait", 10.0),
    )


def robot_model(args: argparse.Namespace) -> Any:
    """The differential-drive model the robot options name (e-puck or e-puck2)."""
    from hbvs.robot.diffdrive import DiffDrive

    return DiffDrive.epuck2() if getattr(args, "epuck2", False) else DiffDrive.epuck1()
