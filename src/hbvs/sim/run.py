"""``hbvs simulate`` as a library call: build the world from a config, run, summarise."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.config import SimConfig, dump_config
from hbvs.control.base import Command, Controller
from hbvs.control.factory import make_controller
from hbvs.core.camera import Camera
from hbvs.core.errors import ConfigError
from hbvs.core.geometry import Pose, wrap_angle
from hbvs.runtime.loop import LoopTiming, RunResult, run_loop
from hbvs.runtime.observe import Observer, RunInfo, close_all, observing, start_observers
from hbvs.runtime.runfolder import close_run_folder, open_run_folder
from hbvs.runtime.shutdown import deferred_signals
from hbvs.runtime.summary import run_summary
from hbvs.sim.build import build_camera, build_scene, build_sensor, make_wall
from hbvs.sim.world import BEHIND_CAMERA, SimDrive, World, visibility_problem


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


class ViewWatch:
    """Counts, from the true pose, the steps where the target's centre is out of view.

    The target's centre is the wall point on the target camera's optical axis; it is in view
    when it projects inside the current image, in front of the camera.
    """

    def __init__(self, world: World) -> None:
        self.world = world
        self.out_of_view = 0
        self.held = 0

    def __call__(self, k: int, t: float, command: Command) -> None:
        """Look at one step."""
        from hbvs.sim.sensors import project

        cam = self.world.camera
        pix, front = project(cam, self.world.pose, self.world.wall.centre[None, :])
        if not (front[0] and cam.contains(pix)[0]):
            self.out_of_view += 1
        if command.status.value == "hold":
            self.held += 1


def _record_hook(
    sensor: object, camera: object, folder: Path, closers: list
) -> Callable[[int, float, Command], None]:
    """A step hook that saves each camera frame (image fidelity) for ``hbvs replay``."""
    import cv2

    from hbvs.core.camera_files import save_camera
    from hbvs.runtime.sources import FrameRecorder
    from hbvs.sim.sensors import ImageSensor

    if not isinstance(sensor, ImageSensor):
        raise ConfigError("recording frames needs the image fidelity")
    frames = FrameRecorder(folder / "frames")
    closers.append(frames.close)
    cv2.imwrite(str(folder / "target.png"), sensor.estimator.target_image)
    save_camera(camera, folder / "camera.yaml")

    def hook(k: int, t: float, command: Command) -> None:
        if sensor.last_image is not None and sensor.last_estimate is not None:
            frames.write(t, sensor.last_image)

    return hook


def _kidnap_hook(config: SimConfig, world: World) -> Callable[[int, float, Command], None]:
    """A step hook that carries the robot away once, at ``faults.kidnap_at_s``."""
    faults = config.faults
    done = [False]

    def hook(k: int, t: float, command: Command) -> None:
        if done[0] or faults.kidnap_at_s is None or t < faults.kidnap_at_s:
            return
        done[0] = True
        p = world.pose
        dx, dz = faults.kidnap_move_m
        world.pose = Pose(
            p.x + dx, p.z + dz, float(wrap_angle(p.phi + math.radians(faults.kidnap_turn_deg)))
        )

    return hook


def _progress_hook(
    config: SimConfig, closers: list[Callable[[], None]]
) -> Callable[[int, float, Command], None]:
    """A step hook that moves a progress bar on stderr."""
    from tqdm import tqdm

    total = int(config.loop.duration_s * config.loop.rate_hz) + 1
    bar = tqdm(total=total, unit="step", desc=f"simulate ({config.fidelity})", leave=False)
    closers.append(bar.close)
    return lambda k, t, c: bar.update(1)


def _observe(
    config: SimConfig,
    camera: Camera,
    sensor: Any,
    drive: SimDrive,
    observers: Sequence[Observer],
    hooks: list[Callable[[int, float, Command], None]],
    closers: list[Callable[[], None]],
) -> Any:
    """Start the observers; returns the sensor the loop is to use (it keeps its measurement)."""
    estimator = getattr(sensor, "estimator", None)
    target = estimator.target_image if estimator is not None else None
    info = RunInfo(config, camera, target, simulated=True)
    start_observers(observers, info)
    closers.append(lambda: close_all(observers))
    watched, hook = observing(observers, sensor, drive.limit, drive.truth)
    hooks.append(hook)
    return watched


def _video_hook(
    config: SimConfig, world: World, sensor: object, path: Path, closers: list
) -> Callable[[int, float, Command], None]:
    """A step hook that writes one video frame per step."""
    from hbvs.sim.render import Renderer
    from hbvs.sim.sensors import ImageSensor, draw_camera_panel
    from hbvs.sim.video import TopDownView, VideoWriter, compose

    cam = world.camera
    top = TopDownView(world.wall, world.start, cam.height, cam.hfov)
    writer = VideoWriter(path, config.loop.rate_hz, (cam.width + cam.height, cam.height))
    closers.append(writer.close)
    renderer = None if isinstance(sensor, ImageSensor) else Renderer(build_scene(config).scene, cam)

    def hook(k: int, t: float, command: Command) -> None:
        if isinstance(sensor, ImageSensor):
            panel = draw_camera_panel(sensor.last_image, sensor.last_estimate, cam)
        else:
            panel = draw_camera_panel(renderer.render(world.pose), None, cam)
        caption = (
            f"t {t:6.1f} s  v {command.v:+.3f} m/s  w {command.w:+.3f} rad/s  {command.status}"
        )
        writer.write(compose(panel, top.draw(world.pose), caption))

    return hook


def summarise(
    config: SimConfig,
    result: RunResult,
    final: Pose,
    controller: Controller,
    wall_s: float,
    watch: ViewWatch | None = None,
) -> dict[str, Any]:
    """The ``summary.json`` of a simulated run: the run's summary and the ground truth (and,
    with the run's ``watch``, whether the target stayed in view).
    """
    pos_err, head_err = pose_error(final)
    reached = pos_err <= config.success.position_m and head_err <= config.success.heading_deg
    summary = run_summary(result, controller, config, wall_s, clock="sim")
    summary.update(
        {
            "reached_target": reached,
            "fidelity": config.fidelity,
            "delay_samples": config.loop.delay_samples,
            "start": config.start.model_dump(),
            "final_pose": {
                "x_m": final.x,
                "z_m": final.z,
                "phi_deg": math.degrees(final.phi),
            },
            "final_error": {"position_m": pos_err, "heading_deg": head_err},
            "success_tolerance": config.success.model_dump(),
            "steps_per_s": result.iterations / wall_s if wall_s > 0 else None,
        }
    )
    if watch is not None:
        summary["target_in_view"] = watch.out_of_view == 0
        summary["steps_out_of_view"] = watch.out_of_view
        summary["steps_without_measurement"] = watch.held
    return summary


def _attach(
    config: SimConfig,
    world: World,
    sensor: Any,
    drive: SimDrive,
    hooks: list[Callable[[int, float, Command], None]],
    closers: list[Callable[[], None]],
    progress: bool,
    video: Path | None,
    record: Path | None,
    observers: Sequence[Observer],
) -> Any:
    """Add the progress bar, video, frame recording and observers to ``hooks``; returns the
    sensor the loop is to use. What was opened before a failure is closed again.
    """
    try:
        if progress:
            hooks.append(_progress_hook(config, closers))
        if video is not None:
            hooks.append(_video_hook(config, world, sensor, Path(video), closers))
        if record is not None:
            hooks.append(_record_hook(sensor, world.camera, Path(record), closers))
        if observers:
            sensor = _observe(config, world.camera, sensor, drive, observers, hooks, closers)
    except BaseException:
        for close in closers:
            close()
        raise
    return sensor


def simulate(
    config: SimConfig,
    out_dir: Path | None = None,
    *,
    figures: bool = True,
    on_step: Callable[[int, float, Command], None] | None = None,
    video: Path | None = None,
    progress: bool = False,
    record: Path | None = None,
    observers: Sequence[Observer] = (),
) -> dict[str, Any]:
    """Run one simulation; with ``out_dir``, write its run folder.

    The run folder holds ``config.toml`` (the resolved configuration), ``log.csv`` (one row a
    step, written as the run goes), ``summary.json`` and, with ``figures``, the plots. With
    ``video`` an MP4 of the camera view beside the path is written; ``progress`` shows a bar on
    stderr; ``record`` (image fidelity) saves every camera frame, the target image and the
    camera's calibration to a folder that ``hbvs replay`` reads; ``observers`` (recorders such as
    a ROS 2 bag writer, :mod:`hbvs.runtime.observe`) see every step and are closed at the end.

    Returns
    -------
    dict
        The summary (as written to ``summary.json``).

    Raises
    ------
    ConfigError
        The start pose cannot see the wall at all.
    """
    camera = build_camera(config)
    world = World(camera, make_wall(config.scene), config.start.pose())
    check_start(config, world)
    rng = np.random.default_rng(config.random_seed)
    sensor = build_sensor(config, world, rng)
    # the stop rule knows the wheels it drives: stepper wheels resolve whole steps, the
    # idealised continuous ones (the default) any move
    resolution = config.robot.resolution() if config.robot.whole_steps else None
    controller = make_controller(config.controller, camera, resolution)
    drive = SimDrive(world, config.robot.drive(), config.robot.whole_steps)
    log = None
    if out_dir is not None:
        log = open_run_folder(out_dir, dump_config(config), controller.telemetry_fields)
    watch = ViewWatch(world)
    hooks: list[Callable[[int, float, Command], None]] = [watch]
    if config.faults.kidnap_at_s is not None:
        hooks.append(_kidnap_hook(config, world))
    if on_step:
        hooks.append(on_step)
    closers: list[Callable[[], None]] = []
    try:
        sensor = _attach(
            config, world, sensor, drive, hooks, closers, progress, video, record, observers
        )
    except BaseException:
        if log is not None:
            log.close()
        raise

    def step(k: int, t: float, command: Command) -> None:
        for hook in hooks:
            hook(k, t, command)

    started = time.perf_counter()
    result = None
    try:
        result = run_loop(sensor, controller, drive, LoopTiming.from_config(config.loop), log, step)
    finally:
        # the log, the video and the summary are written whole: a stop signal now waits for them
        with deferred_signals():
            if log is not None:
                log.close()
            for close in closers:
                close()
            if result is not None:
                wall_s = time.perf_counter() - started
                summary = summarise(config, result, world.pose, controller, wall_s, watch)
                if out_dir is not None:
                    close_run_folder(out_dir, summary, figures)
    return summary
