"""``hbvs teach --from RECORDING``: a route taught from a drive recorded earlier.

A recording is a ROS 2 bag (its images, and its odometry topic or else its command topic), or
a folder of frames (``hbvs run --record``, or any frames with ``timestamps.csv``) with a log of
the commands the wheels carried out (``--odometry LOG.csv``: columns ``t_s``, ``v``, ``w``, as
hbvs's run log has them). Each frame, placed by that motion, goes to the teacher as a live
frame would; nothing drives, so it runs as fast as the frames register.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np

#: Columns a commands log needs.
LOG_COLUMNS = ("t_s", "v", "w")
#: The fastest commands a log may hold (m/s, rad/s): beyond, it is not in these units.
MAX_SPEED_M_S, MAX_TURN_RAD_S = 10.0, 100.0


def recording_options(p: argparse.ArgumentParser) -> None:
    """``teach``'s options for teaching from a recording (``--from`` and how to read it)."""
    from hbvs.cli.args import path_arg

    rec = p.add_argument_group(
        "from a recording",
        "teach from a drive recorded earlier: a ROS 2 bag (images, and its odometry topic or "
        "else its commands), or a folder of frames with the commands the wheels carried out",
    )
    rec.add_argument(
        "--from",
        dest="recording",
        type=path_arg,
        metavar="BAG_OR_FRAMES",
        help="a ROS 2 bag (folder with metadata.yaml, .mcap or .db3; needs hbvs[bags]) or a "
        "folder of frames (timestamps.csv; hbvs run --record); --calibration as for a robot "
        "(a bag's camera_info otherwise)",
    )
    rec.add_argument(
        "--image-topic", metavar="TOPIC", help="bags: the image topic (default: the only one)"
    )
    rec.add_argument(
        "--camera-info-topic",
        metavar="TOPIC",
        help="bags: the CameraInfo topic (default: camera_info beside the image topic)",
    )
    rec.add_argument(
        "--odom-topic",
        metavar="TOPIC",
        help="bags: the nav_msgs/Odometry topic (default: the only one)",
    )
    rec.add_argument(
        "--cmd-topic",
        metavar="TOPIC",
        help="bags without odometry: the Twist or TwistStamped command topic (default: the "
        "only one); naming it uses the commands even when the bag has odometry",
    )
    rec.add_argument(
        "--odometry",
        type=path_arg,
        metavar="LOG.csv",
        help="frame folders: the commands carried out, a CSV with t_s, v, w on the frames' "
        "clock (an hbvs run folder's log.csv)",
    )
    rec.add_argument(
        "--skip-bad-frames",
        action="store_true",
        help="leave out frames that do not decode instead of stopping with exit status 1",
    )


def read_command_log(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (s) and commands (m/s, rad/s) of a log with ``t_s``, ``v`` and ``w`` columns;
    a command that is not a number (a link that failed) counts as a stop.

    Raises
    ------
    InputError
        Missing, unreadable, without those columns, or without a row.
    """
    from hbvs.core.errors import InputError

    t, v, w = [], [], []
    try:
        with Path(path).open(newline="", encoding="utf-8") as f:
            rows = csv.DictReader(f)
            missing = [c for c in LOG_COLUMNS if c not in (rows.fieldnames or [])]
            if missing:
                raise InputError(
                    f"--odometry {path}: no column {', '.join(missing)}: give a log with "
                    "t_s, v and w (an hbvs run folder's log.csv)"
                )
            for n, row in enumerate(rows, start=2):
                try:
                    ti, vi, wi = (float(row[c]) for c in LOG_COLUMNS)
                except (TypeError, ValueError):
                    raise InputError(f"--odometry {path}, line {n}: not a number") from None
                if not math.isfinite(ti):
                    raise InputError(f"--odometry {path}, line {n}: t_s is not finite")
                ok = math.isfinite(vi) and math.isfinite(wi)
                if ok and (abs(vi) > MAX_SPEED_M_S or abs(wi) > MAX_TURN_RAD_S):
                    raise InputError(
                        f"--odometry {path}, line {n}: v {vi:g} m/s, w {wi:g} rad/s is no "
                        f"robot's (at most {MAX_SPEED_M_S:g} m/s and {MAX_TURN_RAD_S:g} rad/s): "
                        "are the columns in m/s and rad/s?"
                    )
                t.append(ti)
                v.append(vi if ok else 0.0)
                w.append(wi if ok else 0.0)
    except FileNotFoundError:
        raise InputError(f"--odometry {path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"--odometry {path}: cannot read it ({exc})") from None
    if not t:
        raise InputError(f"--odometry {path}: no rows")
    order = np.argsort(np.array(t), kind="stable")
    return np.array(t)[order], np.array(v)[order], np.array(w)[order]


def _open(args: argparse.Namespace, config: Any) -> tuple[Any, Any, Any, str]:
    """The frame source, the camera, a function making the motion track once the first frame's
    time is known, and what the motion is.
    """
    from hbvs.core.camera_files import load_camera
    from hbvs.core.errors import InputError
    from hbvs.route.recorded import CommandTrack, PoseTrack
    from hbvs.sources.bag import is_bag, open_bag_camera
    from hbvs.sources.bag_motion import read_motion
    from hbvs.sources.frames import FolderSource

    path: Path = args.recording
    if not path.exists():
        raise InputError(f"--from {path}: no such bag or frame folder")
    if is_bag(path):
        if args.odometry is not None:
            args.usage_error("--odometry is for a frame folder: a bag's motion is its topics")
        motion = read_motion(path, args.odom_topic, args.cmd_topic)  # before opening frames
        source, camera = open_bag_camera(
            path, args.calibration, args.image_topic, args.camera_info_topic, args.skip_bad_frames
        )

        def track(t0_ns: int) -> Any:
            t = (motion.t_ns - t0_ns) / 1e9
            if motion.kind == "odometry":
                return PoseTrack(t, motion.values)
            return CommandTrack(t, motion.values[:, 0], motion.values[:, 1])

        return source, camera, track, f"{motion.kind} on {motion.topic}"
    for flag in ("image_topic", "camera_info_topic", "odom_topic", "cmd_topic"):
        if getattr(args, flag) is not None:
            args.usage_error(f"--{flag.replace('_', '-')} is for a ROS 2 bag; {path} is not one")
    if path.is_file():
        raise InputError(
            f"--from {path} is a file but not a bag (.mcap, .db3): give a ROS 2 bag or a "
            "folder of frames"
        )
    if not (path / "timestamps.csv").is_file():
        raise InputError(
            f"--from {path}: no timestamps.csv in it: a folder of frames to teach from needs "
            "their times (hbvs run --record writes them), a bag needs metadata.yaml"
        )
    if args.calibration is None or args.odometry is None:
        args.usage_error("a frame folder needs --calibration FILE and --odometry LOG.csv")
    t, v, w = read_command_log(args.odometry)
    camera = load_camera(args.calibration)
    source = FolderSource(path, config.loop.rate_hz, skip_bad=args.skip_bad_frames)
    return source, camera, lambda _t0: CommandTrack(t, v, w), f"commands in {args.odometry}"


def teach_from_recording(args: argparse.Namespace, config: Any) -> int:
    """Teach a route from a recording; its exit status (0 taught, 3 too short for a route)."""
    from hbvs.cli.common import EXIT_NOT_REACHED, recorders
    from hbvs.config import dump_config
    from hbvs.record.plan import OutputPlan
    from hbvs.record.runfolder import claim_run_dir
    from hbvs.route.frame import teach_frame
    from hbvs.route.sensor import ImageRegistrar
    from hbvs.route.teach import Teacher
    from hbvs.runtime.step import RunInfo

    with ExitStack() as stack:
        source, camera, make_track, motion = _open(args, config)
        stack.callback(source.close)
        inputs = [args.config, args.calibration, args.odometry]
        recording = args.recording
        plan = OutputPlan.of(
            args,
            inputs if recording.is_dir() else [*inputs, recording],
            [recording] if recording.is_dir() else [],
        ).check()
        run_dir = stack.enter_context(
            claim_run_dir(plan.out, "teach", plan.overwrite, **plan.reads)
        )
        out = run_dir.path
        (out / "config.toml").write_text(dump_config(config), encoding="utf-8")
        taught = {"kind": "recording", "recording": str(recording), "motion": motion}
        teacher = Teacher(
            out,
            camera,
            config.route.keys,
            ImageRegistrar(camera, config.vision),
            1.0 / config.loop.rate_hz,
            taught,
        )
        observers = [teacher, *recorders(args)]
        frame = teach_frame(lambda: teacher.odometry, None)
        info = RunInfo(config, camera, None, simulated=False, frame=frame)
        with ExitStack() as observing:
            for o in observers:
                o.start(info)
                observing.callback(o.close)  # the teacher closes last: it writes the route
            frames, outside = _feed(source, make_track, teacher, observers[1:])
        summary = _summary(args, out, teacher, source, motion, frames, outside)
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"taught {summary['keys']} keys over {summary['length_m']:.2f} m from {frames} "
            f"frames ({motion})"
        )
        print(f"route folder: {out}")
    if not summary["route_written"]:
        print("hbvs teach: the recording moved too little for a route of two keys", file=sys.stderr)
        return EXIT_NOT_REACHED
    return 0


def _feed(source: Any, make_track: Any, teacher: Any, observers: list[Any]) -> tuple[int, int]:
    """Every frame of ``source``, placed by the motion, to the teacher and the recorders; the
    frames taught and those left out before the motion begins.
    """
    from hbvs.control.base import Command, Status
    from hbvs.core.errors import SourceEnded
    from hbvs.core.imageio import check_image
    from hbvs.core.measurement import Measurement
    from hbvs.runtime.step import Step

    track, t_first, frames, outside = None, None, 0, 0
    idle = Command.stop(Status.HOLD, "teaching from a recording")
    while True:
        try:
            t, image = source.read()
        except SourceEnded:
            return frames, outside
        image = check_image(image, "recorded frame")
        if track is None:
            first = getattr(source, "first_stamp_ns", None)
            track = make_track(first if first is not None else 0)
        if not track.covers(t):
            outside += 1  # before the first odometry or command: its place is unknown
            continue
        pose = track.at(t)
        t_first = t if t_first is None else t_first
        measurement = Measurement.invalid(t - t_first, "teaching")
        step = Step(frames, t - t_first, measurement, idle, (0.0, 0.0), (0.0, 0.0), image)
        teacher.see(step, pose)
        for o in observers:
            o.step(step)
        frames += 1


def _summary(
    args: argparse.Namespace,
    out: Path,
    teacher: Any,
    source: Any,
    motion: str,
    frames: int,
    outside: int,
) -> dict[str, Any]:
    """The teaching's summary (and its figure, route.png)."""
    from hbvs.core.errors import InputError
    from hbvs.sim.route_figures import route_figure

    recording, route = args.recording, teacher.route
    if frames == 0:
        raise InputError(
            f"no frame of {recording} falls within its motion ({motion}): nothing to teach"
        )
    summary: dict[str, Any] = {
        "command": "teach",
        "recording": str(recording),
        "motion": motion,
        "frames": frames,
        "frames_before_motion": outside,
        "frames_skipped": list(getattr(source, "skipped", [])),
        "keys": len(teacher.keys),
        "key_reasons": [k.reason for k in teacher.keys],
        "length_m": route.length_m if route is not None else 0.0,
        "teach_time_s": teacher.t_end,
        "route_written": route is not None,
    }
    if route is not None and not args.no_figures:
        keys = np.array([k.pose[:2] for k in route.keys])
        title = f"taught from {recording.name} ({len(keys)} keys)"
        route_figure(out / "route.png", None, route.path[:, :2], keys, [], title)
        summary["figures"] = ["route.png"]
    return summary
