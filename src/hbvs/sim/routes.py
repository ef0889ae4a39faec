"""Teach and repeat in simulation: ``hbvs teach`` and ``hbvs repeat`` without ``--robot``.

Teaching drives one of the shipped shapes (:mod:`hbvs.route.shapes`) in the arena
(:mod:`hbvs.sim.arena`) with a path driver that knows the true pose (the simulator's stand-in
for a person with a joystick), while a :class:`~hbvs.route.teach.Teacher` takes the keys from
the camera and the odometry. Repeating starts where the teaching started (or ``start_offset``
from it) and follows the route by its images alone; the truth only measures how well.
Both logs hold the true pose in the arena's frame (``x_m``, ``z_m``, ``phi_deg``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.config import SimConfig
from hbvs.control.base import Controller
from hbvs.core.errors import ConfigError, EstimationError, InputError
from hbvs.core.geometry import Pose, wrap_angle
from hbvs.record.console import ProgressBar
from hbvs.record.driver import Run, execute
from hbvs.record.summary import RunSummary, SimOutcome, run_summary
from hbvs.route.baselines import BASELINES, TaughtReplay
from hbvs.route.folder import Route, read_route
from hbvs.route.follow import make_follower
from hbvs.route.frame import repeat_frame, teach_frame
from hbvs.route.geometry import compose, relative_pose, track
from hbvs.route.home_view import home_view
from hbvs.route.progress import RouteProgress
from hbvs.route.sensor import Frame, Registrar, RouteSensor
from hbvs.route.shapes import shape_path
from hbvs.route.teach import Teacher
from hbvs.runtime.loop import RunResult
from hbvs.runtime.step import Observer, RunInfo, Step
from hbvs.sim.arena import inside
from hbvs.sim.build import build_camera, build_drive, check_engine, make_wall
from hbvs.sim.faults import Kidnap
from hbvs.sim.route_figures import route_figure
from hbvs.sim.route_world import (
    FrameSensor,
    PathDriver,
    check_fidelity,
    grabber,
    make_registrar,
    route_physics,
    route_timing,
)
from hbvs.sim.world import World

#: No move of the start.
NO_OFFSET = Pose(0.0, 0.0, 0.0)
#: Seconds of slack a route run gets beyond twice its taught duration.
SLACK_S = 30.0


def teach(
    config: SimConfig,
    out_dir: Path,
    *,
    figures: bool = True,
    progress: bool = False,
    observers: Sequence[Observer] = (),
) -> RunSummary:
    """Teach ``config.route.shape`` in the arena; the route folder is ``out_dir``.

    Returns
    -------
    RunSummary
        The teaching run's summary; its ``state`` names the keys taken.
    """
    check_fidelity(config)
    check_engine(config)
    path = shape_path(config.route.shape)
    camera = build_camera(config)
    world = World(camera, make_wall(config.scene), path.pose(0))
    rng = np.random.default_rng(config.random_seed)
    physics = route_physics(config, world)
    drive = build_drive(config, world, physics)
    speed = config.route.teach_speed_m_s
    driver = PathDriver(path, world, speed, config.route.follow.lookahead_m)
    timing = route_timing(config, 2.0 * path.length_m / speed + SLACK_S)
    source = {"kind": "simulation", "shape": config.route.shape, "fidelity": config.fidelity}
    teacher = Teacher(
        out_dir,
        camera,
        config.route.keys,
        make_registrar(config, world, rng),
        timing.period_s,
        source,
    )
    shown: list[Observer] = [teacher]
    if progress:
        shown.append(ProgressBar(f"teach {config.route.shape} ({config.fidelity})"))
    shown.extend(observers)
    frame = teach_frame(lambda: teacher.odometry, path.pose(0))
    info = RunInfo(config, camera, None, simulated=True, frame=frame)
    run = Run(
        info,
        FrameSensor(grabber(config, world, rng, physics)),
        driver,
        drive,
        timing,
        out_dir,
        False,
        shown,
    )

    def finish(result: RunResult, wall_s: float) -> RunSummary:
        summary = run_summary(result, driver, config, wall_s, clock="sim")
        keys = teacher.keys
        state = {
            **summary.state,
            "shape": config.route.shape,
            "keys": len(keys),
            "key_reasons": [k.reason for k in keys],
            "planes_per_key": [
                len(k.planes) for k in (teacher.route.keys if teacher.route else ())
            ],
            "keys_without_plane": [
                k.index for k in (teacher.route.keys if teacher.route else ()) if not k.planes
            ],
            "length_m": teacher.route.length_m if teacher.route else 0.0,
            "teach_time_s": teacher.t_end,
        }
        summary = replace(summary, state=state)
        if figures and teacher.route is not None:
            route = teacher.route
            taught = route.path_truth[:, :2] if route.path_truth is not None else route.path[:, :2]
            keys = np.array([[k.truth.x, k.truth.z] if k.truth else k.pose[:2] for k in route.keys])
            name = f"taught {config.route.shape} ({len(keys)} keys)"
            route_figure(out_dir / "route.png", config.route.arena, taught, keys, [], name)
            summary = summary.with_figures(["route.png"])
        return summary

    return execute(run, finish)


class RouteWatch:
    """Measures a repeat against the taught true path: the cross-track error of each step's
    true pose, placed along the path with the steps (:func:`~hbvs.route.geometry.track`).
    """

    def __init__(self, taught: np.ndarray) -> None:
        self.xz = taught[:, :2]
        self.points: list[tuple[float, float]] = []

    def start(self, run: RunInfo) -> None:
        """Nothing to set up."""

    def step(self, step: Step) -> None:
        """Keep the true position."""
        if step.truth is not None:
            self.points.append((step.truth.x, step.truth.z))

    def close(self) -> None:
        """Nothing to finish."""

    def stats(self) -> dict[str, float | None]:
        """RMSE and largest cross-track error (m), and how far along the taught path (m)."""
        if not self.points:
            return {"cross_track_rmse_m": None, "cross_track_max_m": None, "reached_m": 0.0}
        along, c = track(self.xz, np.array(self.points))
        return {
            "cross_track_rmse_m": float(np.sqrt(np.mean(c**2))),
            "cross_track_max_m": float(np.max(np.abs(c))),
            "reached_m": float(along[-1]),
        }


def _views(route: Route, registrar: Registrar) -> list[Any]:
    views = []
    for key in route.keys:
        image = route.image_of(key) if key.image is not None else None
        try:
            views.append(registrar.view(Frame(0.0, image, key.truth)))
        except EstimationError as exc:
            why = f"route {route.folder}: key {key.index} cannot be used: {exc}"
            raise InputError(why) from None
        except ValueError as exc:
            raise InputError(f"route {route.folder}: key {key.index}: {exc}") from None
    return views


def check_route_camera(route: Route, config: SimConfig) -> None:
    """Refuse a route taught with another camera than the configured one."""
    mine, theirs = build_camera(config), route.camera
    if (mine.width, mine.height) != (theirs.width, theirs.height) or not np.allclose(
        mine.K, theirs.K, rtol=1e-3, atol=1e-3
    ):
        raise InputError(
            f"route {route.folder} was taught with another camera ({theirs.width}x{theirs.height},"
            f" fx {theirs.K[0, 0]:.1f}) than this one ({mine.width}x{mine.height}, fx "
            f"{mine.K[0, 0]:.1f}): repeat with the route's --config {route.folder}/config.toml"
        )


def simulated_route(config: SimConfig, route_dir: Path) -> Route:
    """The route in ``route_dir``, checked for a simulated repeat with ``config``.

    Raises
    ------
    InputError
        Unreadable, not taught in simulation, no key images for image fidelity, another camera.
    ConfigError
        Model fidelity.
    """
    check_fidelity(config)
    check_engine(config)
    route = read_route(route_dir, images=config.fidelity == "image")
    if route.path_truth is None:
        raise InputError(
            f"route {route_dir} was not taught in simulation: it has no true path to start from"
        )
    check_route_camera(route, config)
    if config.fidelity == "image" and any(k.image is None for k in route.keys):
        raise InputError(f"route {route_dir} has no key images: repeat it with --fidelity points")
    return route


def repeat(
    config: SimConfig,
    route_dir: Path,
    out_dir: Path | None,
    *,
    figures: bool = True,
    progress: bool = False,
    observers: Sequence[Observer] = (),
    start_offset: Pose = NO_OFFSET,
    method: str = "hbvs",
) -> RunSummary:
    """Repeat the route in ``route_dir`` in the arena, starting where it was taught (moved by
    ``start_offset``, in the taught start's frame), with hbvs's follower or one of the
    baselines (``method``: ``odometry``, ``heading``; :mod:`hbvs.route.baselines`).

    Raises
    ------
    InputError
        The route cannot be read or used (another camera, no truth to start from).
    ConfigError
        The configuration cannot repeat it (model fidelity, a start outside the arena).
    """
    route = simulated_route(config, route_dir)
    camera = build_camera(config)
    start = compose(Pose(*route.path_truth[0]), start_offset)
    if not inside(config.route.arena, start.x, start.z, 0.05):
        raise ConfigError(f"the start ({start.x:.2f} m, {start.z:.2f} m) is outside the arena")
    world = World(camera, make_wall(config.scene), start)
    rng = np.random.default_rng(config.random_seed)
    registrar = make_registrar(config, world, rng)
    views = _views(route, registrar)
    progress_state = RouteProgress()
    resolution = config.robot.resolution() if config.robot.whole_steps else None
    follower: Controller
    if method == "hbvs":
        follower = make_follower(route, config, camera, resolution, progress_state)
    elif method in BASELINES:
        gain = config.route.follow.heading_gain if method == "heading" else 0.0
        follower = TaughtReplay(route, progress_state, float(camera.K[0, 0]), gain)
    else:
        raise ConfigError(f"no repeat method {method!r}: choose hbvs, {', '.join(BASELINES)}")
    s_keys = [k.s_m for k in route.keys]
    physics = route_physics(config, world)
    grab = grabber(config, world, rng, physics)
    frontend = config.route.follow.home_frontend
    home = home_view(route, registrar, frontend) if method == "hbvs" else None
    sensor = RouteSensor(grab, registrar, views, progress_state, s_keys, home)
    kidnap = Kidnap.from_faults(config.faults)
    drive = build_drive(config, world, physics, [kidnap] if kidnap else [])
    watch = RouteWatch(route.path_truth)
    shown: list[Observer] = [watch]
    if progress:
        shown.append(ProgressBar(f"repeat ({config.fidelity})"))
    shown.extend(observers)
    timing = route_timing(config, 2.0 * route.teach_time_s + SLACK_S)
    frame = repeat_frame(route.path, Pose(*route.path_truth[0]))
    info = RunInfo(config, camera, None, simulated=True, frame=frame)
    run = Run(info, sensor, follower, drive, timing, out_dir, False, shown)

    def finish(result: RunResult, wall_s: float) -> RunSummary:
        summary = repeat_summary(config, result, wall_s, follower, route, start, world.pose, watch)
        if figures and out_dir is not None and watch.points:
            taught = route.path_truth[:, :2]
            keys = np.array([[k.truth.x, k.truth.z] for k in route.keys if k.truth])
            xz = np.array(watch.points)
            title = f"repeat ({method}): {len(route.keys)} keys"
            runs = [(method, xz, "-", "tab:blue")]
            route_figure(out_dir / "route.png", config.route.arena, taught, keys, runs, title)
            summary = summary.with_figures(["route.png"])
        return summary

    return execute(run, finish)


def repeat_summary(
    config: SimConfig,
    result: RunResult,
    wall_s: float,
    follower: Controller,
    route: Route,
    start: Pose,
    final_pose: Pose,
    watch: RouteWatch,
) -> RunSummary:
    """A repeat's summary: the error at the last key's true pose, the cross-track error
    against the taught path, the time against the teaching's.
    """
    target = route.keys[-1].truth or Pose(*route.path_truth[-1])
    final = relative_pose(target, final_pose)
    pos_err = math.hypot(final.x, final.z)
    head_err = abs(math.degrees(float(wrap_angle(final.phi))))
    reached = pos_err <= config.success.position_m and head_err <= config.success.heading_deg
    sim = SimOutcome(
        fidelity=config.fidelity,
        delay_samples=config.loop.delay_samples,
        start={"x_m": start.x, "z_m": start.z, "phi_deg": math.degrees(start.phi)},
        final_pose=final,
        position_error_m=pos_err,
        heading_error_deg=head_err,
        reached_target=reached,
        success_tolerance=config.success.model_dump(),
        steps_per_s=result.iterations / wall_s if wall_s > 0 else None,
    )
    summary = run_summary(result, follower, config, wall_s, clock="sim", sim=sim)
    taught = route.teach_time_s
    state = {
        **summary.state,
        **watch.stats(),
        "route": str(route.folder),
        "keys": len(route.keys),
        "keys_left_out": list(route.skipped),
        "teach_time_s": taught,
        "repeat_over_teach": result.t_end_s / taught if taught > 0 else None,
        "method": getattr(follower, "name", ""),
    }
    return replace(summary, state=state)
