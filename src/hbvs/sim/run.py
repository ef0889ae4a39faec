"""``hbvs simulate`` as a library call: build the world from a config, run, summarise."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hbvs.config import SimConfig
from hbvs.control.base import Controller
from hbvs.control.factory import make_controller
from hbvs.core.errors import ConfigError
from hbvs.core.geometry import Pose, wrap_angle
from hbvs.record.console import ProgressBar
from hbvs.record.driver import Run, execute
from hbvs.record.frames import ReplayRecording
from hbvs.record.summary import RunSummary, SimOutcome, run_summary
from hbvs.robot.diffdrive import quickest_homing_s
from hbvs.runtime.loop import LoopTiming, RunResult
from hbvs.runtime.step import Observer, RunInfo
from hbvs.sim.build import (
    build_camera,
    build_drive,
    build_physics,
    build_scene,
    build_sensor,
    check_engine,
    make_wall,
)
from hbvs.sim.faults import Kidnap
from hbvs.sim.observers import Odometry, SimVideo, Travel, ViewWatch
from hbvs.sim.world import BEHIND_CAMERA, World, visibility_problem


def check_start(config: SimConfig, world: World) -> None:
    """Refuse a start the run cannot begin from, with one line saying why.

    A camera at or beyond the wall, or outside the room, cannot start. A target behind the
    camera is a start only for a controller that searches.
    """
    problem = visibility_problem(world.start, world.wall)
    room = config.scene.room
    x, z = world.start.x, world.start.z
    if room.enabled and not (abs(x) < room.half_width_m and z > -room.back_m):
        problem = f"the start ({x:g} m, {z:g} m) is outside the room"
    searches = config.controller.search.wraps(config.controller.resolved == "seed")
    if problem == BEHIND_CAMERA and searches:
        return
    if problem:
        raise ConfigError(f"the start pose cannot see the wall ({problem}): choose another start")


def pose_error(pose: Pose) -> tuple[float, float]:
    """Distance (m) and absolute heading error (deg) of a pose from the target ``(0, 0, 0)``."""
    return math.hypot(pose.x, pose.z), abs(math.degrees(float(wrap_angle(pose.phi))))


def summarise(
    config: SimConfig,
    result: RunResult,
    final: Pose,
    controller: Controller,
    wall_s: float,
    watch: ViewWatch | None = None,
    travel: Travel | None = None,
    odometry: Odometry | None = None,
) -> RunSummary:
    """The summary of a simulated run: the run's summary and the ground truth (with the run's
    ``watch``, whether the target stayed in view; with its ``travel``, how far it drove), and the
    time the wheel limit allows from its start.
    """
    pos_err, head_err = pose_error(final)
    start = config.start.pose()
    limit = quickest_homing_s(start.x, start.z, start.phi, config.robot.drive())
    reached = pos_err <= config.success.position_m and head_err <= config.success.heading_deg
    sim = SimOutcome(
        fidelity=config.fidelity,
        delay_samples=config.loop.delay_samples,
        start=config.start.model_dump(),
        final_pose=final,
        position_error_m=pos_err,
        heading_error_deg=head_err,
        reached_target=reached,
        success_tolerance=config.success.model_dump(),
        steps_per_s=result.iterations / wall_s if wall_s > 0 else None,
        steps_out_of_view=watch.out_of_view if watch is not None else None,
        steps_without_measurement=watch.held if watch is not None else None,
        path_m=travel.path_m if travel is not None else None,
        turn_rad=travel.turn_rad if travel is not None else None,
        limit_s=limit,
        world=config.world.engine,
        odometry_drift=odometry.drift if odometry is not None else None,
    )
    return run_summary(result, controller, config, wall_s, clock="sim", sim=sim)


def simulate(
    config: SimConfig,
    out_dir: Path | None = None,
    *,
    figures: bool = True,
    video: Path | None = None,
    progress: bool = False,
    record: Path | None = None,
    observers: Sequence[Observer] = (),
) -> RunSummary:
    """Run one simulation; with ``out_dir``, write its run folder.

    The run folder holds ``config.toml`` (the resolved configuration), ``log.csv`` (one row a
    step, written as the run goes), ``summary.json`` and, with ``figures``, the plots. With
    ``video`` an MP4 of the camera view beside the path is written; ``progress`` shows a bar on
    stderr; ``record`` (image fidelity) saves every camera frame, the target image and the
    camera's calibration to a folder that ``hbvs replay`` reads; ``observers`` (recorders such as
    a ROS 2 bag writer, :mod:`hbvs.runtime.step`) see every step and are closed at the end.

    Returns
    -------
    RunSummary
        The summary (as written to ``summary.json``).

    Raises
    ------
    ConfigError
        The start pose cannot see the wall at all.
    """
    check_engine(config)
    camera = build_camera(config)
    world = World(camera, make_wall(config.scene), config.start.pose())
    check_start(config, world)
    rng = np.random.default_rng(config.random_seed)
    physical = config.world.engine != "kinematic"
    sim_scene = build_scene(config) if physical else None
    physics = build_physics(config, world, sim_scene)
    sensor = build_sensor(config, world, rng, sim_scene, physics)
    # the stop rule knows the wheels it drives: stepper wheels resolve whole steps, the
    # idealised continuous ones (the default) any move
    resolution = config.robot.resolution() if config.robot.whole_steps else None
    controller = make_controller(config.controller, camera, resolution, config.robot.drive().limit)
    kidnap = Kidnap.from_faults(config.faults)
    events = [kidnap] if kidnap is not None else []
    drive = build_drive(config, world, physics, events)
    watch = ViewWatch(world)
    travel = Travel()
    odometry = Odometry()
    shown: list[Observer] = [watch, travel, odometry]
    if progress:
        shown.append(ProgressBar(f"simulate ({config.fidelity})"))
    if video is not None:
        shown.append(SimVideo(Path(video), config, world))
    if record is not None:
        shown.append(ReplayRecording(Path(record)))
    shown.extend(observers)
    estimator = getattr(sensor, "estimator", None)
    target = estimator.target_image if estimator is not None else None
    info = RunInfo(config, camera, target, simulated=True)
    timing = LoopTiming.from_config(config.loop)
    run = Run(info, sensor, controller, drive, timing, out_dir, figures, shown)

    def finish(result: RunResult, wall_s: float) -> RunSummary:
        return summarise(config, result, world.pose, controller, wall_s, watch, travel, odometry)

    return execute(run, finish)
