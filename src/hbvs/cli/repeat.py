"""``hbvs repeat``: follow a taught route by its images (in simulation, in the arena).

Exit status: 0 the route was followed and the last key reached, 3 the run ended without it,
1 a bad input (a missing or damaged route, a route from another camera).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from hbvs.cli.args import model_number, parse_start, path_arg
from hbvs.cli.common import EXIT_NOT_REACHED, recorders, report_real_run
from hbvs.cli.robot_args import robot_options, ros2_camera_options, ros2_options
from hbvs.cli.teach import common_options, common_overrides, refuse_world_off_simulation
from hbvs.config.sections import LoopConfig
from hbvs.sim.route_faults import ROUTE_FAULTS

#: A repeat on a robot gets this long beyond its route for the homing at the last key, seconds:
#: the homing matches features in every frame, at the rate the machine allows (on two busy
#: cores, 640x480 frames, about 2 Hz).
HOMING_ALLOWANCE_S = 60.0


def add_parser(sub: Any) -> None:
    """Register ``repeat`` and its options."""
    rp = sub.add_parser(
        "repeat",
        help="follow a taught route by its key images and home at its last key",
        description="Repeat a route taught with hbvs teach, in simulation: start where it was "
        "taught (or --start-offset from there), find the place along the route from the images, "
        "steer on the lateral and heading error to the taught path through every key without "
        "stopping, and home at the last key with the fov_homing endgame. The configuration is "
        "the route's own (ROUTE/config.toml) unless --config names another. Its log holds the "
        "true pose (arena frame); the summary the cross-track error against the taught path. "
        "Exit status 0: the last key reached; 3: not reached.",
    )
    rp.add_argument("route", type=path_arg, help="the route folder (hbvs teach --out)")
    rp.add_argument(
        "--fidelity",
        choices=["points", "image"],
        help="as the route was taught (default: the route's configuration)",
    )
    rp.add_argument(
        "--start-offset",
        type=parse_start,
        metavar="X,Z,PHI_DEG",
        help="start this far from the taught start, in its frame (m right, m ahead, deg left)",
    )
    rp.add_argument(
        "--fault",
        choices=list(ROUTE_FAULTS),
        default="none",
        help="simulation: what changed since the teaching (see docs/routes.md): brighter, "
        "darker (exposure and tone curve), lamp (an uneven light), occluder, kidnap, odometry "
        "(10%% scale error and drift), missing1, missing3 (keys deleted, from a copy of the "
        "route in the run folder), start_off (0.2 m to the right)",
    )
    rp.add_argument(
        "--method",
        choices=["hbvs", "odometry", "heading"],
        default="hbvs",
        help="hbvs (default); or a baseline: odometry (replay the taught drive blind), heading "
        "(the same, steered by the key image's horizontal offset, as BearNav)",
    )
    common_options(rp, "repeat")
    robot = rp.add_argument_group(
        "on a robot",
        "repeat on hardware instead of in simulation: the route's key images "
        "against a live camera, in real time, with hbvs run's safety (every way out stops the "
        "robot)",
    )
    robot_options(robot, required=False)
    robot.add_argument("--camera", help="device index, file, URL, pipeline, epuck, ros2[:TOPIC]")
    robot.add_argument(
        "--calibration", type=path_arg, help="the camera's calibration (default: the route's)"
    )
    robot.add_argument(
        "--duration",
        type=model_number(LoopConfig, "duration_s"),
        metavar="SECONDS",
        help="time limit (default: twice the teaching and 30 s, at least [loop] duration_s, "
        "and a minute for the homing at the last key)",
    )
    ros2_camera_options(robot)
    rp.set_defaults(func=run, usage_error=rp.error)


def run(args: argparse.Namespace) -> int:
    """``hbvs repeat``."""
    from hbvs.cli.configs import resolve_flags
    from hbvs.core.geometry import Pose
    from hbvs.core.tomlio import deep_merge
    from hbvs.record.plan import OutputPlan
    from hbvs.record.runfolder import claim_run_dir
    from hbvs.route.folder import read_route
    from hbvs.sim.route_faults import without_keys
    from hbvs.sim.routes import repeat

    route_dir = Path(args.route)
    read_route(route_dir, images=False)  # a clear line for a missing or damaged route, first
    config_file = args.config
    if config_file is None and (route_dir / "config.toml").is_file():
        config_file = route_dir / "config.toml"
    overrides, fault_offset, deleted = ROUTE_FAULTS[args.fault]
    config = resolve_flags(config_file, deep_merge(common_overrides(args), overrides))
    if args.robot is not None:
        if args.fault != "none":
            args.usage_error("--fault is for simulation: a robot meets its own")
        refuse_world_off_simulation(args)
        return repeat_on_robot(args, config, route_dir, config_file)
    for given, flag in (
        (args.camera, "--camera"),
        (args.calibration, "--calibration"),
        (args.duration, "--duration"),
    ):
        if given is not None:
            args.usage_error(f"{flag} is for repeating on a robot: name it with --robot")
    if args.start_offset is not None and any(fault_offset):
        args.usage_error(f"--fault {args.fault} moves the start itself: leave out --start-offset")
    plan = OutputPlan.of(args, [config_file], [route_dir]).check()
    o = args.start_offset or dict(zip(("x_m", "z_m", "phi_deg"), fault_offset, strict=True))
    offset = Pose(o["x_m"], o["z_m"], math.radians(o["phi_deg"]))
    show = args.progress or (sys.stderr.isatty() and not args.json)
    with claim_run_dir(plan.out, "repeat", plan.overwrite, **plan.reads) as run_dir:
        if deleted:  # the keys are deleted from a copy: the route folder stays as it was
            route_dir = without_keys(route_dir, run_dir.path / f"route-{args.fault}", deleted)
        summary = repeat(
            config,
            route_dir,
            run_dir.path,
            figures=not args.no_figures,
            progress=show,
            start_offset=offset,
            method=args.method,
            observers=recorders(args),
        )
    if args.json:
        print(json.dumps(summary.as_dict(), indent=2))
    else:
        print_repeat(summary, run_dir.path)
    return 0 if summary["reached_target"] else EXIT_NOT_REACHED


def print_repeat(summary: Any, folder: Path) -> None:
    """Say how a simulated repeat went: the route followed (with the time against the teaching
    only when it reached the last key), how it ended, the run folder.
    """
    st, d = summary.state, summary.as_dict()
    fe = d["final_error"]
    rmse, worst = st["cross_track_rmse_m"], st["cross_track_max_m"]
    track = (
        f"cross-track {rmse * 1000:.1f} mm RMS, {worst * 1000:.1f} mm at most"
        if rmse is not None
        else "no cross-track error measured"
    )
    verdict = "last key reached" if d["reached_target"] else "last key NOT reached"
    ratio = st["repeat_over_teach"]
    if d["reached_target"]:
        pace = f"{ratio:.2f} x the teaching" if ratio is not None else "the teaching's time unknown"
        print(f"repeated {st['keys']} keys in {summary.end_time_s:.1f} s ({pace}): {track}")
    else:  # an interrupted or failed repeat did not repeat the route: no time ratio
        switches = st.get("key_switches", 0)
        print(
            f"followed a route of {st['keys']} keys for {summary.end_time_s:.1f} s "
            f"({switches} key switches) without reaching its last: {track}"
        )
    print(
        f"ended {summary.stop_reason}: error {fe['position_m'] * 1000:.2f} mm, "
        f"{fe['heading_deg']:.3f} deg: {verdict}"
    )
    print(f"run folder: {folder}")


def _route_with_images(route_dir: Path) -> Any:
    """The route, which a camera can follow only by its key images."""
    from hbvs.core.errors import InputError
    from hbvs.route.folder import read_route

    route = read_route(route_dir)
    if any(k.image is None for k in route.keys):
        raise InputError(
            f"route {route_dir} has no key images (points fidelity): teach it with images"
        )
    return route


def _key_views(route: Any, camera: Any, config: Any) -> tuple[Any, list[Any]]:
    """The image registrar and each key's view (an estimator on its image)."""
    from hbvs.core.errors import EstimationError, InputError
    from hbvs.route.sensor import Frame, ImageRegistrar

    if (camera.width, camera.height) != (route.camera.width, route.camera.height):
        raise InputError(
            f"route {route.folder} was taught at {route.camera.width}x{route.camera.height}, "
            f"the camera's calibration is {camera.width}x{camera.height}: teach it with this "
            "camera"
        )
    registrar = ImageRegistrar(camera, config.vision)
    try:
        views = [registrar.view(Frame(0.0, route.image_of(k))) for k in route.keys]
    except EstimationError as exc:
        raise InputError(f"route {route.folder}: a key image cannot be used: {exc}") from None
    return registrar, views


def repeat_on_robot(
    args: argparse.Namespace, config: Any, route_dir: Path, config_file: Any
) -> int:
    """``hbvs repeat ROUTE --robot ... --camera ...``: the route on hardware, in real time."""
    from contextlib import ExitStack

    from hbvs.cli.robot_io import open_robot_safely, open_run_camera
    from hbvs.record.console import StatusLine
    from hbvs.record.driver import Run, execute
    from hbvs.record.plan import OutputPlan
    from hbvs.record.runfolder import claim_run_dir
    from hbvs.record.summary import RealOutcome, run_summary
    from hbvs.robot.ros2_topics import is_ros2_spec
    from hbvs.route.folder import CAMERA_FILE
    from hbvs.route.follow import make_follower
    from hbvs.route.frame import repeat_frame
    from hbvs.route.geometry import relative_pose
    from hbvs.route.home_view import home_view
    from hbvs.route.progress import RouteProgress
    from hbvs.route.sensor import LiveGrab, RouteSensor
    from hbvs.runtime.loop import LoopTiming
    from hbvs.runtime.step import RunInfo
    from hbvs.sources.ros2 import open_ros2_camera, run_camera

    if args.camera is None:
        args.usage_error("the following arguments are required with --robot: --camera")
    route = _route_with_images(route_dir)
    calibration = args.calibration or route_dir / CAMERA_FILE
    plan = OutputPlan.of(args, [config_file, calibration], [route_dir]).check()
    ros2 = ros2_options(args)
    timing = LoopTiming.from_config(config.loop, realtime=True)
    seconds = args.duration or (
        max(timing.duration_s, 2.0 * route.teach_time_s + 30.0) + HOMING_ALLOWANCE_S
    )
    timing = replace(timing, duration_s=seconds)
    with ExitStack() as stack:
        ros2_source = None
        if is_ros2_spec(args.camera):
            ros2_source, camera = open_ros2_camera(calibration, args.camera, ros2)
            stack.callback(ros2_source.close)  # closed however the set-up below fails
        else:
            camera = run_camera(calibration, args.camera)
        registrar, views = _key_views(route, camera, config)
        progress = RouteProgress()
        resolution = config.robot.resolution()
        follower = make_follower(route, config, camera, resolution, progress)
        run_dir = stack.enter_context(
            claim_run_dir(plan.out, "repeat", plan.overwrite, **plan.reads)
        )
        drive, link = open_robot_safely(args, stack, ros2)
        observers = recorders(args)
        if not args.json and sys.stderr.isatty():
            observers.append(StatusLine())
        source = open_run_camera(args, stack, ros2, drive, link, ros2_source)
        grab = LiveGrab(source, camera, 1.0 / timing.period_s)
        s_keys = [k.s_m for k in route.keys]
        home = home_view(route, registrar, config.route.follow.home_frontend)
        sensor = RouteSensor(grab, registrar, views, progress, s_keys, home)
        info = RunInfo(config, camera, None, simulated=False, frame=repeat_frame(route.path, None))
        run = Run(info, sensor, follower, drive, timing, run_dir.path, False, observers)

        def summarise(result: Any, wall_s: float) -> Any:
            last = route.keys[-1].pose
            pose = follower.state.pose
            estimate = relative_pose(last, pose) if pose is not None else None
            tally = getattr(source, "tally", None)  # a ROS 2 camera counts its frames
            real = RealOutcome(estimate, grab.frames, None, tally.totals() if tally else None)
            return run_summary(result, follower, config, wall_s, real=real)

        summary = execute(run, summarise)
    return report_real_run(summary, run_dir.path, args.json, "hbvs repeat")
