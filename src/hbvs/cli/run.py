"""``hbvs run``: home a real robot to the target image.

Exit status: 0 the target was reached, 3 the run ended without it (time limit, target lost,
the controller failed), 1 a fault (camera lost, robot lost) or a bad input, 128 + N
a stop signal N (the robot is stopped and the run folder finished first).
"""

from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from hbvs.cli.args import path_arg, run_options
from hbvs.cli.common import recorders, report_real_run
from hbvs.cli.configs import run_config
from hbvs.cli.robot_args import robot_options, ros2_camera_options, ros2_options
from hbvs.cli.robot_io import open_robot_safely, open_run_camera


def add_parser(sub: Any) -> None:
    """Register ``run`` and its options."""
    rn = sub.add_parser("run", help="home a real robot to the target image")
    rn.add_argument(
        "--camera", required=True, help="device index, file, URL, pipeline, epuck, ros2[:TOPIC]"
    )
    robot_options(rn)
    run_options(rn, calibration_required=False)
    ros2_camera_options(rn)
    rn.add_argument(
        "--record", type=path_arg, metavar="DIR", help="save the frames for replay (a new folder)"
    )
    rn.add_argument(
        "--bag",
        type=path_arg,
        metavar="DIR",
        help="write the run as a ROS 2 bag (MCAP) in a new or empty folder, never replaced "
        "(needs hbvs[bags]): the camera images as they came (mono8, bgr8), camera_info, "
        "/cmd_vel (Twist), the estimated pose (PoseStamped, frame target_optical_frame); "
        "hbvs replay reads it",
    )
    rn.set_defaults(func=run)


def camera_reads(args: argparse.Namespace) -> tuple[list[Any], list[Path]]:
    """What ``run`` reads, no output may touch: the target, calibration and configuration
    files, and the camera when it is a video file (a file) or a frame folder (a folder).
    """
    spec = str(args.camera or "")
    camera = Path(spec) if spec.strip() and "\0" not in spec else None
    inputs: list[Any] = [args.target, args.calibration, args.config]
    folders: list[Path] = []
    if camera is not None and camera.is_dir():
        folders.append(camera)
    elif camera is not None and camera.is_file():
        inputs.append(camera)
    return inputs, folders


def run(args: argparse.Namespace) -> int:
    """``hbvs run``: home a real robot."""
    from hbvs.control.factory import make_controller
    from hbvs.core.imageio import read_image
    from hbvs.record.console import StatusLine
    from hbvs.record.driver import run_session
    from hbvs.record.frames import FrameRecorder
    from hbvs.record.plan import OutputPlan
    from hbvs.record.runfolder import claim_run_dir
    from hbvs.robot.ros2_topics import is_ros2_spec
    from hbvs.runtime.sensor import CameraSensor
    from hbvs.sources.ros2 import open_ros2_camera, run_camera
    from hbvs.vision.tracking import make_estimator

    config = run_config(args)
    plan = OutputPlan.of(args, *camera_reads(args)).check()  # before any work
    ros2 = ros2_options(args)
    ros2_source = None
    if is_ros2_spec(args.camera):  # one subscription: camera_info now, the frames in the run
        ros2_source, camera = open_ros2_camera(args.calibration, args.camera, ros2)
    else:
        camera = run_camera(args.calibration, args.camera)  # a calibration file is required
    with ExitStack() as stack:
        if ros2_source is not None:
            stack.callback(ros2_source.close)  # closed however the set-up below fails
        target = read_image(args.target)
        estimator = make_estimator(target, camera, config.vision)  # checks the target first
        run_dir = stack.enter_context(claim_run_dir(plan.out, "run", plan.overwrite, **plan.reads))
        drive, link = open_robot_safely(args, stack, ros2)
        observers = recorders(args)
        if args.record:
            observers.insert(0, stack.enter_context(FrameRecorder(args.record)))
        if not args.json and sys.stderr.isatty():
            observers.append(StatusLine())
        source = open_run_camera(args, stack, ros2, drive, link, ros2_source)
        controller = make_controller(
            config.controller, camera, config.robot.resolution(), config.robot.drive().limit
        )
        summary = run_session(
            config,
            CameraSensor(source, estimator),
            controller,
            drive,
            run_dir.path,
            realtime=True,
            observers=observers,
        )
    return report_real_run(summary, run_dir.path, args.json)
