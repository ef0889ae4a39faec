"""Runs on real images: a camera (or recorded frames) -> the estimator -> a controller -> a robot.

The same run folder as ``hbvs simulate`` (``config.toml``, ``log.csv`` written as the run goes,
``summary.json``, figures), without ground truth.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.camera import Camera
from hbvs.config import SimConfig, dump_config
from hbvs.control.base import Command, Controller
from hbvs.control.fov_homing import FovHomingController
from hbvs.control.seed import SeedController
from hbvs.errors import ConfigError, RobotError
from hbvs.loop import Drive, run_loop
from hbvs.measurement import Measurement
from hbvs.robot.diffdrive import DiffDrive
from hbvs.runlog import close_run_folder, open_run_folder
from hbvs.sources import FrameRecorder, Source
from hbvs.vision.estimator import Estimate, Estimator


def make_controller(config: SimConfig, camera: Camera) -> Controller:
    """The controller the configuration names, for this camera."""
    name = config.controller.resolved
    if name == "seed":
        return SeedController(config.controller.seed, camera.alpha_x)
    if name == "fov_homing":
        return FovHomingController(config.controller.fov_homing, camera.hfov)
    raise ConfigError(f"unknown controller {name!r}")


class CameraSensor:
    """A source and the estimator: the loop's sensor on real images.

    Parameters
    ----------
    source : Source
        Where images come from (a :class:`~hbvs.sources.LatestFrame` for a live camera).
    estimator : Estimator
        The front end, built on the target image.
    recorder : FrameRecorder, optional
        Saves every frame used (for ``hbvs replay``).
    """

    def __init__(
        self, source: Source, estimator: Estimator, recorder: FrameRecorder | None = None
    ) -> None:
        self.source = source
        self.estimator = estimator
        self.recorder = recorder
        self.last_image: np.ndarray | None = None
        self.last_estimate: Estimate | None = None
        self.frames = 0

    def measure(self, t: float) -> Measurement:
        """Read a frame and estimate; source errors propagate to the loop."""
        t0 = time.perf_counter()
        _, image = self.source.read()
        waited = time.perf_counter() - t0
        self.frames += 1
        self.last_image = image
        if self.recorder is not None:
            self.recorder.write(t, image)
        self.last_estimate = self.estimator.estimate(image, t)
        return self.last_estimate.measurement.with_timings(capture=waited)


def status_line(stream: Any = sys.stderr) -> Callable[[int, float, Command], None]:
    """A hook that keeps one live status line up to date."""

    def show(k: int, t: float, command: Command) -> None:
        stream.write(
            f"\r t {t:6.1f} s  step {k:5d}  v {command.v:+.3f} m/s  w {command.w:+.3f} rad/s  "
            f"{command.status.value:9s} {command.message[:40]:40s}"
        )
        stream.flush()

    return show


def run_session(
    config: SimConfig,
    sensor: Any,
    controller: Controller,
    drive: Drive,
    out_dir: Path | None,
    *,
    realtime: bool,
    figures: bool = True,
    on_step: Callable[[int, float, Command], None] | None = None,
) -> dict[str, Any]:
    """Run the loop on real images and write the run folder; returns the summary."""
    timing = replace(
        config.loop.timing(),
        realtime=realtime,
        delay_samples=0 if realtime else config.loop.delay_samples,
    )
    log = None
    if out_dir is not None:
        log = open_run_folder(out_dir, dump_config(config), controller.telemetry_fields)
    started = time.perf_counter()
    try:
        result = run_loop(sensor, controller, drive, timing, log, on_step)
    finally:
        if log is not None:
            log.close()
    wall = time.perf_counter() - started
    last = getattr(sensor, "last_estimate", None)
    est_pose = None
    if last is not None and last.measurement.pose_scaled is not None:
        ps = last.measurement.pose_scaled
        d = config.controller.fov_homing.wall_distance_estimate_m
        est_pose = {"x_m": ps.x_over_d * d, "z_m": ps.z_over_d * d, "phi_deg": math.degrees(ps.phi)}
    summary: dict[str, Any] = {
        "converged": result.stop_reason in ("converged", "at target"),
        "stop_reason": result.stop_reason,
        "message": result.message,
        "controller": config.controller.resolved,
        "case": getattr(controller, "case", None) or None,
        "iterations": result.iterations,
        "run_time_s": result.t_end_s,
        "rate_hz": config.loop.rate_hz,
        "final_estimate": est_pose,
        "wall_time_s": wall,
    }
    if out_dir is not None:
        close_run_folder(out_dir, summary, figures)
    return summary


def parse_robot(spec: str, protocol: str, baud: int, robot: DiffDrive) -> tuple[Drive, Any]:
    """A drive from a robot spec: ``epuck:PORT``, ``dry-run`` or ``ros2:TOPIC``.

    Returns the drive and the e-puck link (``None`` for other robots).
    """
    if spec == "dry-run":
        from hbvs.robot.epuck import DryRunDrive

        return DryRunDrive(robot), None
    kind, _, arg = spec.partition(":")
    if kind == "epuck" and arg:
        from hbvs.robot.epuck import EpuckDrive, EpuckLink

        link = EpuckLink(arg, protocol, baud, max_steps=int(robot.max_steps_per_s))  # type: ignore[arg-type]
        return EpuckDrive(link, robot), link
    if kind == "ros2":
        from hbvs.robot.ros2 import Ros2Drive

        return Ros2Drive(arg or "/cmd_vel", robot), None
    raise RobotError(f"unknown robot {spec!r}: use epuck:PORT, dry-run or ros2:TOPIC")
