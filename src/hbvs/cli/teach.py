"""``hbvs teach``: record a route of key images (in simulation: one of the shipped shapes).

Exit status: 0 the route was taught and written, 3 the drive ended before the route's end (its
keys so far are written), 1 a bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from hbvs.cli.args import (
    OVERWRITE_HELP,
    default,
    model_number,
    path_arg,
    positive,
    rerun_option,
    world_options,
    world_overrides,
)
from hbvs.cli.common import EXIT_NOT_REACHED, recorders
from hbvs.cli.robot_args import robot_options, ros2_camera_options
from hbvs.cli.teach_recorded import recording_options
from hbvs.config.model import SimConfig
from hbvs.config.route import RouteConfig
from hbvs.config.sections import LoopConfig

#: ``--still``'s default: standing this long after moving ends a teaching by listening, seconds.
STILL_S = 5.0
#: The shipped route shapes (``[route] shape``).
SHAPES = ("straight", "l", "s", "loop", "eight")


def add_parser(sub: Any) -> None:
    """Register ``teach`` and its options."""
    tc = sub.add_parser(
        "teach",
        help="teach a route: drive it once and keep key images, odometry and planes",
        description="Teach a route and write its folder: key images, the odometry between "
        "them, the planes they see, the homography between consecutive keys, the calibration "
        "and the configuration; hbvs repeat follows it. Three ways: in simulation (default), "
        "drive one of the shipped shapes in the arena (four textured walls and a floor), its "
        "log holding the true pose (x_m, z_m, phi_deg, arena frame); on a robot (--robot, "
        "--camera), driven by hand from this terminal, or on a ROS 2 robot by its teleop "
        "while hbvs listens (--listen); from a recording (--from), a ROS 2 bag "
        "or a folder of frames. Exit status 0: taught; 3: the drive ended early.",
    )
    tc.add_argument(
        "--shape",
        choices=SHAPES,
        help=f"the route (default {default(RouteConfig, 'shape')}): straight 0.9 m; l: 0.5 m, "
        "a quarter turn left, 0.4 m; s: two 50-degree bends; loop: a rounded rectangle driven "
        "twice; eight: a figure eight (it crosses itself)",
    )
    tc.add_argument(
        "--fidelity",
        choices=["points", "image"],
        help="rendered images through the vision front end (default), or projected points",
    )
    tc.add_argument(
        "--speed",
        type=model_number(RouteConfig, "teach_speed_m_s"),
        metavar="M/S",
        help=f"speed of the drive (default {default(RouteConfig, 'teach_speed_m_s'):g})",
    )
    common_options(tc, "teach")
    robot = tc.add_argument_group(
        "on a robot",
        "drive a robot by hand from this terminal (keys: w forward, x back, a/d "
        "forward left/right, j/l turn on the spot, s stop, +/- faster/slower, q done) while "
        "the camera's frames become the route's keys; the robot is stopped however it ends; "
        "with --listen, a ROS 2 teleop drives instead and hbvs hears it",
    )
    robot_options(robot, required=False)
    robot.add_argument("--camera", help="device index, file, URL, pipeline, epuck, ros2[:TOPIC]")
    robot.add_argument("--calibration", type=path_arg, help="the camera's calibration")
    robot.add_argument(
        "--turn-rate",
        type=positive(float, most=20),
        default=0.8,
        metavar="RAD/S",
        help="turn rate of j and l (a and d arc at half of it; default 0.8)",
    )
    robot.add_argument(
        "--duration",
        type=model_number(LoopConfig, "duration_s"),
        default=600.0,
        metavar="SECONDS",
        help="the longest drive (default 600)",
    )
    robot.add_argument(
        "--listen",
        action="store_true",
        help="ROS 2: do not drive; hear a teleop (or any driver) on the robot's command topic "
        "(--robot ros2[:TOPIC]; Twist or TwistStamped), or its odometry (--listen-odom), and "
        "teach from what the robot is heard doing; hbvs publishes one zero command at the end",
    )
    robot.add_argument(
        "--listen-odom",
        metavar="TOPIC",
        help="with --listen: place the frames by this nav_msgs/Odometry topic (the robot "
        "driver's wheel odometry) instead of the commands heard",
    )
    robot.add_argument(
        "--still",
        type=positive(float, most=600),
        metavar="SECONDS",
        help="with --listen: the teaching ends once the robot has stood still this long after "
        f"moving (default {STILL_S:g})",
    )
    ros2_camera_options(robot)
    recording_options(tc)
    tc.set_defaults(func=run, usage_error=tc.error)


def common_options(p: argparse.ArgumentParser, command: str) -> None:
    """The options ``teach`` and ``repeat`` share."""
    p.add_argument("--config", type=path_arg, help="TOML file with any part of the configuration")
    world_options(p)
    p.add_argument(
        "--rate",
        type=model_number(LoopConfig, "rate_hz"),
        metavar="HZ",
        help=f"loop rate (default {default(LoopConfig, 'rate_hz'):g})",
    )
    p.add_argument(
        "--seed", type=model_number(SimConfig, "random_seed"), help="random seed (default 0)"
    )
    p.add_argument("--out", type=path_arg, help=f"output folder (default runs/{command}-DATE-TIME)")
    p.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument(
        "--progress", action="store_true", help="show a progress bar (default: on a terminal)"
    )
    p.add_argument("--json", action="store_true", help="print summary.json instead of text")
    p.add_argument(
        "--bag",
        type=path_arg,
        metavar="DIR",
        help="write the run as a ROS 2 bag (MCAP) in a new or empty folder, never replaced "
        "(needs hbvs[bags]): the camera images, camera_info, /cmd_vel, the pose estimate "
        "(the follower's; teaching: the odometry) and in simulation the true pose, both in "
        "the route's frame (route_optical_frame: the taught start); hbvs replay reads it",
    )
    rerun_option(p)


def put(o: dict[str, Any], path: str, value: Any) -> None:
    """Set ``o[a][b]... = value`` for ``path = "a.b..."`` (nothing for ``None``)."""
    if value is None:
        return
    *heads, last = path.split(".")
    for h in heads:
        o = o.setdefault(h, {})
    o[last] = value


def common_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The config tables the shared flags set."""
    o: dict[str, Any] = {}
    put(o, "fidelity", args.fidelity)
    put(o, "loop.rate_hz", args.rate)
    put(o, "random_seed", args.seed)
    o.update(world_overrides(args))
    return o


def refuse_world_off_simulation(args: argparse.Namespace) -> None:
    """``--world`` and ``--floor-friction`` choose a simulator: a usage error elsewhere."""
    for value, flag in ((args.world, "--world"), (args.floor_friction, "--floor-friction")):
        if value is not None:
            args.usage_error(f"{flag} is for simulation: a robot or a recording is its own world")


def run(args: argparse.Namespace) -> int:
    """``hbvs teach``."""
    from hbvs.cli.configs import resolve_flags
    from hbvs.record.plan import OutputPlan
    from hbvs.record.runfolder import claim_run_dir
    from hbvs.sim.routes import teach

    o = common_overrides(args)
    put(o, "route.shape", args.shape)
    put(o, "route.teach_speed_m_s", args.speed)
    config = resolve_flags(args.config, o)
    check_teach_options(args)
    if args.recording is not None:
        from hbvs.cli.teach_recorded import teach_from_recording

        for given, flag in (
            (args.robot, "--robot"),
            (args.camera, "--camera"),
            (args.shape, "--shape"),
            (args.speed, "--speed"),
        ):
            if given is not None:
                args.usage_error(f"--from teaches from a recording: leave out {flag}")
        return teach_from_recording(args, config)
    if args.robot is not None:
        from hbvs.cli.teach_robot import teach_on_robot

        return teach_on_robot(args, config)
    if args.camera is not None:
        args.usage_error("--camera teaches on a robot: name it with --robot")
    plan = OutputPlan.of(args, [args.config]).check()
    show = args.progress or (sys.stderr.isatty() and not args.json)
    with claim_run_dir(plan.out, "teach", plan.overwrite, **plan.reads) as run_dir:
        summary = teach(
            config,
            run_dir.path,
            figures=not args.no_figures,
            progress=show,
            observers=recorders(args),
        )
    if args.json:
        print(json.dumps(summary.as_dict(), indent=2))
    else:
        st = summary.state
        print(
            f"taught {st['shape']} ({config.fidelity} fidelity): {st['length_m']:.2f} m in "
            f"{st['teach_time_s']:.1f} s, {st['keys']} keys; ended {summary.stop_reason}"
        )
        print(f"route folder: {run_dir.path}")
    if not (run_dir.path / "route.json").is_file():
        print(
            "hbvs teach: no route written: the drive gave fewer than two keys (a time limit or "
            "a rate too low for the route?)",
            file=sys.stderr,
        )
        return EXIT_NOT_REACHED
    return 0 if summary.converged else EXIT_NOT_REACHED


#: Options of teaching from a recording (``--from``).
RECORDING_ONLY = (
    "image_topic",
    "camera_info_topic",
    "odom_topic",
    "cmd_topic",
    "odometry",
)


def check_teach_options(args: argparse.Namespace) -> None:
    """Refuse options of another way of teaching than the one asked for (a usage error)."""
    flag = {name: "--" + name.replace("_", "-") for name in (*RECORDING_ONLY, "calibration")}
    if args.recording is None:
        given = [flag[n] for n in RECORDING_ONLY if getattr(args, n) is not None]
        if args.skip_bad_frames:
            given.append("--skip-bad-frames")
        if given:
            args.usage_error(f"{', '.join(given)}: for teaching from a recording (--from)")
        if args.robot is None and args.calibration is not None:
            args.usage_error("--calibration is for teaching on a robot or from a recording")
    elif args.fidelity is not None:
        args.usage_error("--fidelity is for simulation: a recording's fidelity is its images")
    if args.recording is not None or args.robot is not None:
        refuse_world_off_simulation(args)
    if args.robot is not None and args.shape is not None:
        args.usage_error("--shape is for simulation: on a robot, you drive the route")
    if not args.listen:
        for value, flag in ((args.listen_odom, "--listen-odom"), (args.still, "--still")):
            if value is not None:
                args.usage_error(f"{flag} is for teaching by listening: add --listen")
    elif args.robot is None:
        args.usage_error("--listen teaches on a ROS 2 robot: --robot ros2 --camera ros2")
    elif args.still is None:
        args.still = STILL_S
