"""``hbvs run``: home a real robot to the target image.

Exit status: 0 the target was reached, 3 the run ended without it (time limit, target lost,
the controller failed), 1 a fault (camera lost, robot lost) or a bad input, 128 + N
a stop signal N (the robot is stopped and the run folder finished first).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from hbvs.cli.common import (
    exit_status,
    path_arg,
    recorders,
    robot_model,
    robot_options,
    ros2_camera_options,
    ros2_options,
    run_config,
    run_options,
    run_outputs,
)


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


def run(args: argparse.Namespace) -> int:
    """``hbvs run``: home a real robot."""
    from hbvs.control.factory import make_controller
    from hbvs.core.imageio import read_image
    from hbvs.robot.factory import open_robot
    from hbvs.robot.ros2_camera import run_camera
    from hbvs.runtime.bag import check_bag_output
    from hbvs.runtime.rerun_log import check_rerun_output
    from hbvs.runtime.runfolder import prepare_out_dir
    from hbvs.runtime.session import CameraSensor, run_session, status_line
    from hbvs.runtime.shutdown import stop_on_signal, stop_robot
    from hbvs.runtime.sources import FrameRecorder, open_live_camera
    from hbvs.vision.tracking import make_estimator

    config = run_config(args)
    outputs = run_outputs(args)  # --out and --record, checked before any work
    if args.bag is not None:
        check_bag_output(args.bag, **outputs, others=[args.out, args.record])
    if args.rerun is not None:
        others = {"--record": args.record, "--bag": args.bag}
        check_rerun_output(
            args.rerun, overwrite=args.overwrite, **outputs, created=[args.out], others=others
        )
    ros2 = ros2_options(args)
    camera = run_camera(args.calibration, args.camera, ros2)  # the file, or ROS 2 camera_info
    target = read_image(args.target)
    estimator = make_estimator(target, camera, config.vision)  # checks the target first
    out = prepare_out_dir(args.out, "run", args.overwrite, **outputs)
    robot = robot_model(args)
    drive, link = open_robot(ros2.robot_spec(args.robot), args.protocol, args.baud, robot)
    source = recorder = None
    try:
        with stop_on_signal(drive):  # from here on, a stop signal stops the robot at once
            recorder = FrameRecorder(args.record) if args.record else None
            source = open_live_camera(ros2.camera_spec(args.camera), link)
            sensor = CameraSensor(source, estimator, recorder)
            controller = make_controller(config.controller, camera, config.robot.resolution())
            hook = status_line() if not args.json and sys.stderr.isatty() else None
            summary = run_session(
                config,
                sensor,
                controller,
                drive,
                out,
                realtime=True,
                on_step=hook,
                observers=recorders(args),
            )
    finally:
        stop_robot(drive)
        if source is not None:
            source.close()
        if recorder is not None:
            recorder.close()
        if link is not None:
            link.close()
    if not args.json:
        print(file=sys.stderr)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"ended {summary['stop_reason']} after {summary['run_time_s']:.1f} s: "
            f"{summary['message']}"
        )
        print(f"run folder: {out}")
    return exit_status(summary)
