"""The robot and its camera for a run on hardware (``run``, ``repeat``): opened in the order
that keeps the robot safe, each closed (and the robot stopped) however the run ends.
"""

from __future__ import annotations

import argparse
from contextlib import ExitStack
from typing import Any

from hbvs.cli.robot_args import robot_model


def open_robot_safely(args: argparse.Namespace, stack: ExitStack, ros2: Any) -> tuple[Any, Any]:
    """Open the robot ``--robot`` names on ``stack``: from then on a stop signal stops it,
    and it is stopped and its link closed however the run ends. Returns ``(drive, link)``.
    """
    from hbvs.robot.factory import open_robot
    from hbvs.runtime.shutdown import stop_on_signal, stop_robot

    spec = ros2.robot_spec(args.robot)
    drive, link = open_robot(spec, args.protocol, args.baud, robot_model(args))
    if link is not None:
        stack.callback(link.close)
    stack.callback(stop_robot, drive)
    stack.enter_context(stop_on_signal(drive))  # from here on, a signal stops the robot
    return drive, link


def open_run_camera(
    args: argparse.Namespace, stack: ExitStack, ros2: Any, drive: Any, link: Any, ros2_source: Any
) -> Any:
    """Open the ``--camera`` source on ``stack`` (the last thing set up: on the way out the
    robot is stopped first, then the camera closed). A ROS 2 camera opened already (for its
    camera_info) is read through :class:`~hbvs.sources.camera.LatestFrame`.
    """
    from hbvs.runtime.shutdown import stop_robot
    from hbvs.sources.camera import LatestFrame, open_live_camera

    if ros2_source is not None:  # the freshest frame, as open_live_camera hands out
        source = LatestFrame(ros2_source)
    else:
        source = open_live_camera(ros2.camera_spec(args.camera), link)
    stack.callback(source.close)
    stack.callback(stop_robot, drive)  # however the run ends, the robot stops before all
    return source
