"""The run driver: one way to set a run up around the loop, run it, and tear it down.

Simulated and real runs alike: the run folder (``config.toml``, ``log.csv`` written as the run
goes), the observers started in order, the loop, then, however the loop ended (normally, an
exception, a stop signal), every observer closed and the summary written whole. What was set up
before a failure in setting up is closed again (``contextlib.ExitStack``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

from hbvs.config import SimConfig, dump_config
from hbvs.control.base import Controller
from hbvs.record.runfolder import close_run_folder, open_run_folder
from hbvs.record.summary import RealOutcome, RunSummary, estimated_pose, run_summary
from hbvs.runtime.clock import WALL_CLOCK, Clock
from hbvs.runtime.loop import Drive, LoopTiming, RunResult, run_loop
from hbvs.runtime.sensor import CameraSensor
from hbvs.runtime.shutdown import deferred_signals
from hbvs.runtime.step import Observer, RunInfo, Seeing, Sensor, StepObserver


@dataclass(frozen=True)
class Run:
    """A run, ready to go.

    Attributes
    ----------
    info : RunInfo
        What the run is (configuration, camera, target image), for the observers.
    sensor : Sensor
        What the loop measures with.
    controller : Controller
        What it steers with.
    drive : Drive
        What it moves.
    timing : LoopTiming
        Period, delay, duration, real time or not.
    out_dir : pathlib.Path or None
        The run folder (already claimed), or ``None`` for no files.
    figures : bool
        Draw the figures into the run folder at the end.
    observers : sequence of Observer
        Recorders and displays, shown every step after the log, in order.
    clock : Clock
        What a real-time loop paces itself on.
    """

    info: RunInfo
    sensor: Sensor | Seeing
    controller: Controller
    drive: Drive
    timing: LoopTiming
    out_dir: Path | None = None
    figures: bool = True
    observers: Sequence[Observer] = ()
    clock: Clock = WALL_CLOCK

    @property
    def config(self) -> SimConfig:
        """The resolved configuration."""
        return self.info.config


def execute(run: Run, summarise: Callable[[RunResult, float], RunSummary]) -> RunSummary:
    """Set the run up, run the loop, tear it down, and return (and write) its summary.

    Parameters
    ----------
    run : Run
        The run.
    summarise : callable
        ``summarise(result, wall_s)``: the summary of the loop's result (``wall_s``: the loop's
        wall-clock seconds), called after every observer is closed.

    Returns
    -------
    RunSummary
        As written to ``summary.json`` (with the figures named, where drawn).
    """
    with ExitStack() as setup:
        observers: list[StepObserver] = []
        if run.out_dir is not None:
            fields = run.controller.telemetry_fields
            log = open_run_folder(run.out_dir, dump_config(run.config), fields)
            setup.callback(log.close)
            observers.append(log)
        for observer in run.observers:
            setup.callback(observer.close)  # closed even if its start fails half way
            observer.start(run.info)
            observers.append(observer)
        teardown = setup.pop_all()  # set up whole: the loop's end closes it all
    started = time.perf_counter()
    result = None
    failed: Exception | None = None
    try:
        result = run_loop(run.sensor, run.controller, run.drive, run.timing, observers, run.clock)
    finally:
        # the log, the recordings and the summary are finished whole: a stop signal now is
        # raised after them; a recording that cannot be finished (a full disk) does not cost
        # the summary: it is written, then the failure raised
        with deferred_signals():
            try:
                teardown.close()
            except Exception as exc:
                failed = exc
            if result is not None:
                summary = summarise(result, time.perf_counter() - started)
                if run.out_dir is not None:
                    summary = close_run_folder(run.out_dir, summary, run.figures)
    if failed is not None:
        raise failed
    return summary


def run_session(
    config: SimConfig,
    sensor: CameraSensor,
    controller: Controller,
    drive: Drive,
    out_dir: Path | None,
    *,
    realtime: bool,
    figures: bool = True,
    observers: Sequence[Observer] = (),
    clock: Clock = WALL_CLOCK,
) -> RunSummary:
    """Run the loop on real images (a robot, or a replay) and write the run folder.

    ``observers`` (recorders, the status line) see every step and are closed however the run
    ends. The summary has no truth: the last estimate, in metres, and the frames read.
    """
    info = RunInfo(config, sensor.estimator.camera, sensor.estimator.target_image, False)
    timing = LoopTiming.from_config(config.loop, realtime=realtime)
    if realtime and sensor.loop_hz is None:  # a camera slower than the loop is reported
        sensor.loop_hz = 1.0 / timing.period_s
    run = Run(info, sensor, controller, drive, timing, out_dir, figures, observers, clock)

    def summarise(result: RunResult, wall_s: float) -> RunSummary:
        last = sensor.last_estimate.measurement if sensor.last_estimate else None
        d_hat = config.controller.wall_distance_estimate_m
        skipped = getattr(sensor.source, "skipped", None)  # recorded frames left out
        real = RealOutcome(
            estimated_pose(last, d_hat),
            sensor.frames,
            tuple(skipped) if skipped is not None else None,
            sensor.camera_frames(),
        )
        return run_summary(result, controller, config, wall_s, real=real)

    return execute(run, summarise)
