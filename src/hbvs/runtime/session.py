"""Runs on real images: a camera (or recorded frames) -> the estimator -> a controller -> a robot.

The same run folder as ``hbvs simulate`` (``config.toml``, ``log.csv`` written as the run goes,
``summary.json``, figures), without ground truth.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.config import SimConfig, dump_config
from hbvs.control.base import Command, Controller
from hbvs.core.imageio import check_image
from hbvs.core.measurement import Measurement
from hbvs.runtime.loop import Drive, LoopTiming, run_loop
from hbvs.runtime.observe import Observer, RunInfo, close_all, observing, start_observers
from hbvs.runtime.runfolder import close_run_folder, open_run_folder
from hbvs.runtime.shutdown import deferred_signals
from hbvs.runtime.sources import FrameRecorder, Source
from hbvs.runtime.summary import estimated_pose, run_summary
from hbvs.vision.estimator import Estimate, Estimator


class CameraSensor:
    """A source and the estimator: the loop's sensor on real images.

    Parameters
    ----------
    source : Source
        Where images come from (a :class:`~hbvs.runtime.sources.LatestFrame` for a live camera).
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
        """Read a frame and estimate; source errors (and unusable frames: ``None``, a wrong
        shape or dtype, see :func:`~hbvs.core.imageio.check_image`) propagate to the loop as
        :class:`~hbvs.core.errors.InputError`.
        """
        t0 = time.perf_counter()
        _, image = self.source.read()
        received = getattr(self.source, "arrived_s", None)  # live cameras only
        image = check_image(image, "camera frame")
        waited = time.perf_counter() - t0
        self.frames += 1
        self.last_image = image
        if self.recorder is not None:
            self.recorder.write(t, image)
        self.last_estimate = self.estimator.estimate(image, t)
        m = self.last_estimate.measurement.with_timings(capture=waited)
        # a live frame's age now: how long it waited for us, and the estimate's own time (a
        # recorded frame is as old as the replay wants: none)
        return m.with_latency(time.monotonic() - received) if received else m


def status_line(stream: Any = sys.stderr) -> Callable[[int, float, Command], None]:
    """A hook that keeps one live status line up to date (with the mean rate so far, Hz)."""

    def show(k: int, t: float, command: Command) -> None:
        rate = f"{k / t:5.1f} Hz" if t > 0 else "    - Hz"
        stream.write(
            f"\r t {t:6.1f} s  step {k:5d}  {rate}  v {command.v:+.3f} m/s  "
            f"w {command.w:+.3f} rad/s  {command.status.value:9s} {command.message[:40]:40s}"
        )
        stream.flush()

    return show


def run_session(
    config: SimConfig,
    sensor: CameraSensor,
    controller: Controller,
    drive: Drive,
    out_dir: Path | None,
    *,
    realtime: bool,
    figures: bool = True,
    on_step: Callable[[int, float, Command], None] | None = None,
    observers: Sequence[Observer] = (),
) -> dict[str, Any]:
    """Run the loop on real images and write the run folder; returns the summary.

    ``observers`` (recorders, :mod:`hbvs.runtime.observe`) see every step and are closed
    however the run ends.
    """
    timing = LoopTiming.from_config(config.loop, realtime=realtime)
    log = None
    if out_dir is not None:
        log = open_run_folder(out_dir, dump_config(config), controller.telemetry_fields)
    loop_sensor: Any = sensor
    if observers:
        target = sensor.estimator.target_image
        info = RunInfo(config, sensor.estimator.camera, target, simulated=False)
        try:
            start_observers(observers, info)
        except BaseException:
            if log is not None:
                log.close()
            raise
        loop_sensor, watch = observing(observers, sensor, drive.limit, drive.truth)
        on_step = _both(on_step, watch)
    started = time.perf_counter()
    result = None
    try:
        result = run_loop(loop_sensor, controller, drive, timing, log, on_step)
    finally:
        # the log and the summary are written whole: a stop signal now is raised after them
        with deferred_signals():
            if log is not None:
                log.close()
            close_all(observers)
            if result is not None:
                summary = run_summary(result, controller, config, time.perf_counter() - started)
                last = sensor.last_estimate.measurement if sensor.last_estimate else None
                d_hat = config.controller.wall_distance_estimate_m
                summary["final_estimate"] = estimated_pose(last, d_hat)
                summary["frames"] = sensor.frames
                if (skipped := getattr(sensor.source, "skipped", None)) is not None:
                    summary["frames_skipped"] = list(skipped)  # recorded frames left out
                if out_dir is not None:
                    close_run_folder(out_dir, summary, figures)
    return summary


def _both(
    a: Callable[[int, float, Command], None] | None, b: Callable[[int, float, Command], None]
) -> Callable[[int, float, Command], None]:
    """One step hook calling ``a`` (if any), then ``b``."""
    if a is None:
        return b

    def hook(k: int, t: float, command: Command) -> None:
        a(k, t, command)
        b(k, t, command)

    return hook
