"""``hbvs replay``: estimates and commands for recorded frames or a ROS 2 bag, offline."""

from __future__ import annotations

import argparse
import json
from typing import Any

from hbvs.cli.args import path_arg, run_options
from hbvs.cli.common import exit_status, recorders
from hbvs.cli.configs import run_config


def add_parser(sub: Any) -> None:
    """Register ``replay`` and its options."""
    rp = sub.add_parser(
        "replay",
        help="estimates and commands for recorded frames or a ROS 2 bag, offline",
        description="Run the estimator and the controller on recorded frames (a dry-run "
        "robot), one frame a loop step: a folder of frames, or a ROS 2 bag (a rosbag2 folder "
        "in MCAP or sqlite3, or one .mcap or .db3 file; needs hbvs[bags]) with sensor_msgs/Image "
        "or CompressedImage (JPEG, PNG) frames, taken in the bag's order (log time); the log's "
        "clock is the step over the loop rate, not the recording's stamps. A bag's "
        "camera_info gives the calibration when --calibration is not given (a file given "
        "wins; a camera_info that disagrees is reported). The run "
        "ends with 'end of frames' after the last one. A frame that is missing or cannot be "
        "decoded ends the replay with exit status 1, naming it; with --skip-bad-frames it is "
        "left out and named in the summary (frames_skipped). Exit status 0: the controller "
        "converged; 3: it did not; 1: bad input, a bad frame or a frame that is not an image.",
    )
    rp.add_argument(
        "frames",
        type=path_arg,
        metavar="FRAMES_OR_BAG",
        help="folder of frames (timestamps.csv optional), or a ROS 2 bag (folder with "
        "metadata.yaml, or a .mcap or .db3 file)",
    )
    rp.add_argument(
        "--image-topic",
        metavar="TOPIC",
        help="bags: the Image or CompressedImage topic (default: the bag's only image topic)",
    )
    rp.add_argument(
        "--camera-info-topic",
        metavar="TOPIC",
        help="bags: the CameraInfo topic giving the calibration (default: camera_info beside "
        "the image topic, e.g. /camera/camera_info for /camera/image_raw)",
    )
    rp.add_argument(
        "--skip-bad-frames",
        action="store_true",
        help="leave out missing or undecodable frames (counted in the summary) instead of "
        "ending the replay with exit status 1",
    )
    run_options(rp, calibration_required=False)
    rp.set_defaults(func=run, usage_error=rp.error)


def _open_source(args: argparse.Namespace, config: Any) -> tuple[Any, Any, dict[str, list[Any]]]:
    """The frames, the calibration, and what the run folder must not touch."""
    from hbvs.core.camera_files import load_camera
    from hbvs.core.errors import InputError
    from hbvs.sources.bag import is_bag, open_bag_camera
    from hbvs.sources.frames import FolderSource

    path = args.frames
    inputs = [args.target, args.calibration, args.config]
    if is_bag(path):
        source, camera = open_bag_camera(
            path, args.calibration, args.image_topic, args.camera_info_topic, args.skip_bad_frames
        )
        where = {"inputs": inputs, "folders": []}
        where["folders" if path.is_dir() else "inputs"].append(path)
        return source, camera, where
    if args.image_topic or args.camera_info_topic:
        args.usage_error(
            f"--image-topic and --camera-info-topic are for ROS 2 bags; {path} is not one "
            "(a bag is a folder with metadata.yaml, or a .mcap or .db3 file)"
        )
    if args.calibration is None:
        args.usage_error("the following arguments are required for a frame folder: --calibration")
    if path.is_file():
        raise InputError(
            f"{path} is a file: replay reads a folder of frames or a ROS 2 bag (a folder with "
            "metadata.yaml, or a .mcap or .db3 file)"
        )
    camera = load_camera(args.calibration)
    source = FolderSource(path, config.loop.rate_hz, skip_bad=args.skip_bad_frames)
    return source, camera, {"inputs": inputs, "folders": [path]}


def _warn_gaps(source: object) -> None:
    """One warning when a bag's frames miss many of the camera's by their stamps."""
    import warnings

    from hbvs.core.errors import HbvsWarning
    from hbvs.sources.frame_tally import gap_message

    gaps = getattr(source, "frame_gaps", None)
    if callable(gaps) and (message := gap_message(source.topic, gaps())):
        warnings.warn(message, HbvsWarning, stacklevel=2)


def run(args: argparse.Namespace) -> int:
    """``hbvs replay``."""
    from hbvs.control.factory import make_controller
    from hbvs.core.errors import InputError
    from hbvs.core.imageio import read_image
    from hbvs.record.driver import run_session
    from hbvs.record.plan import OutputPlan
    from hbvs.record.runfolder import claim_run_dir
    from hbvs.robot.dryrun import DryRunDrive
    from hbvs.runtime.sensor import CameraSensor
    from hbvs.vision.tracking import make_estimator

    config = run_config(args)
    source, camera, where = _open_source(args, config)
    try:
        plan = OutputPlan.of(args, **where).check()
        with claim_run_dir(plan.out, "replay", plan.overwrite, **plan.reads) as run_dir:
            out = run_dir.path
            estimator = make_estimator(read_image(args.target), camera, config.vision)
            sensor = CameraSensor(source, estimator)
            summary = run_session(
                config,
                sensor,
                make_controller(
                    config.controller, camera, config.robot.resolution(), config.robot.drive().limit
                ),
                DryRunDrive(config.robot.drive()),
                out,
                realtime=False,
                observers=recorders(args),
            )
            if source.error is not None and not summary["iterations"]:
                run_dir.discard(force=True)
                raise InputError(source.error)
    finally:
        source.close()
    _warn_gaps(source)
    if args.json:
        print(json.dumps(summary.as_dict(), indent=2))
    else:
        skipped = f", {len(source.skipped)} bad frames left out" if source.skipped else ""
        print(
            f"{sensor.frames} frames replayed{skipped}, ended {summary['stop_reason']}; "
            f"log: {out / 'log.csv'}"
        )
    if source.error is not None:
        raise InputError(f"{source.error} (the replay stopped there; its log is in {out})")
    return exit_status(summary)
