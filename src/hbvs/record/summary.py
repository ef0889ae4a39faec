"""The summary of a run: one typed record for simulated and real runs, and its ``summary.json``.

:class:`RunSummary` is what :func:`~hbvs.sim.run.simulate` and the real-run driver return. Code
reads its attributes (``summary.stop_reason``, ``summary.sim.position_error_m``); it is also a
read-only mapping over the JSON it is written as, so ``summary["stop_reason"]`` reads the file's
field of that name.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

from hbvs.config import SimConfig
from hbvs.control.base import Controller
from hbvs.core.geometry import Pose
from hbvs.core.measurement import Measurement
from hbvs.runtime.loop import RunResult, StopReason
from hbvs.runtime.shutdown import signal_name


def _pose_json(pose: Pose) -> dict[str, float]:
    return {"x_m": pose.x, "z_m": pose.z, "phi_deg": math.degrees(pose.phi)}


@dataclass(frozen=True)
class SimOutcome:
    """What a simulation knows of a run's end: the truth.

    Attributes
    ----------
    fidelity : str
        ``model``, ``points`` or ``image``.
    delay_samples : int
        Command delay of the run, samples.
    start : Mapping
        The start pose as configured (``x_m``, ``z_m``, ``phi_deg``).
    final_pose : Pose
        The true final pose in the target frame, metres and radians.
    position_error_m, heading_error_deg : float
        Distance from the target, metres; absolute heading error, degrees.
    reached_target : bool
        Both errors within ``success_tolerance``.
    success_tolerance : Mapping
        ``position_m`` and ``heading_deg`` of ``[success]``.
    steps_per_s : float or None
        Simulated steps per wall-clock second.
    steps_out_of_view, steps_without_measurement : int or None
        Steps with the target's centre out of the camera's view, and steps the controller held
        for want of a measurement (``None`` where nobody counted).
    path_m, turn_rad : float or None
        Distance the wheels drove (metres) and their total turning (radians), ``None`` where
        nobody counted.
    limit_s : float or None
        The quickest rotate-straight-rotate homing from the start at the wheel limit, seconds
        (:func:`~hbvs.robot.diffdrive.quickest_homing_s`): the run's time is judged against it.
    world : str
        The engine that simulated the world (``kinematic`` or ``mujoco``).
    odometry_drift : tuple of float or None
        How far the wheel odometry, integrated from the start, ended from the true pose:
        metres and degrees (slip, worn wheels); ``None`` where nobody counted.
    """

    fidelity: str
    delay_samples: int
    start: Mapping[str, float]
    final_pose: Pose
    position_error_m: float
    heading_error_deg: float
    reached_target: bool
    success_tolerance: Mapping[str, float]
    steps_per_s: float | None
    steps_out_of_view: int | None = None
    steps_without_measurement: int | None = None
    path_m: float | None = None
    turn_rad: float | None = None
    limit_s: float | None = None
    world: str = "kinematic"
    odometry_drift: tuple[float, float] | None = None

    @property
    def target_in_view(self) -> bool | None:
        """Whether the target's centre stayed in view at every step (``None``: not counted)."""
        return None if self.steps_out_of_view is None else self.steps_out_of_view == 0

    def as_dict(self) -> dict[str, Any]:
        """The summary fields of the truth, as in ``summary.json``."""
        out = {
            "reached_target": self.reached_target,
            "fidelity": self.fidelity,
            "world": self.world,
            "delay_samples": self.delay_samples,
            "start": dict(self.start),
            "final_pose": _pose_json(self.final_pose),
            "final_error": {
                "position_m": self.position_error_m,
                "heading_deg": self.heading_error_deg,
            },
            "success_tolerance": dict(self.success_tolerance),
            "steps_per_s": self.steps_per_s,
        }
        if self.steps_out_of_view is not None:
            out["target_in_view"] = self.target_in_view
            out["steps_out_of_view"] = self.steps_out_of_view
            out["steps_without_measurement"] = self.steps_without_measurement
        if self.path_m is not None:
            out["path_m"] = self.path_m
            out["turn_rad"] = self.turn_rad
        if self.limit_s is not None:
            out["limit_s"] = self.limit_s
        if self.odometry_drift is not None:
            out["odometry_drift"] = {
                "position_m": self.odometry_drift[0],
                "heading_deg": self.odometry_drift[1],
            }
        return out


@dataclass(frozen=True)
class RealOutcome:
    """What a run on real images knows of its end.

    Attributes
    ----------
    final_estimate : Pose or None
        The last pose estimate in metres (scaled by the controller's wall distance), if any.
    frames : int
        Camera frames read.
    frames_skipped : tuple of str or None
        Recorded frames left out as bad (a replay), ``None`` for a live camera.
    camera_frames : Mapping or None
        Frames published, received and lost on the way (a ROS 2 camera: ``published``,
        ``received``, ``lost``; a bag: its stamps' ``expected`` and ``missing``), or ``None``.
    """

    final_estimate: Pose | None
    frames: int
    frames_skipped: tuple[str, ...] | None = None
    camera_frames: Mapping[str, Any] | None = None

    def as_dict(self) -> dict[str, Any]:
        """The summary fields of a real run, as in ``summary.json``."""
        est = self.final_estimate
        out: dict[str, Any] = {
            "final_estimate": _pose_json(est) if est is not None else None,
            "frames": self.frames,
        }
        if self.frames_skipped is not None:
            out["frames_skipped"] = list(self.frames_skipped)
        if self.camera_frames is not None:
            out["camera_frames"] = dict(self.camera_frames)
        return out


@dataclass(frozen=True, eq=False)  # compared as the mapping it is
class RunSummary(Mapping[str, Any]):
    """How a run went, for every run: how it ended, the controller's state, the timing.

    Attributes
    ----------
    stop_reason : StopReason
        How the run ended; ``message`` says more.
    message : str
        Detail for the user.
    signal : str or None
        The stop signal that ended the run (``SIGINT``, ``SIGTERM``, ``SIGHUP``), if any.
    robot_stop : str or None
        How the final stop went: ``confirmed``, ``sent``, ``not confirmed`` or ``failed: ...``.
    watchdog_stops : int
        Times the watchdog stopped the robot during the run.
    controller : str
        The controller's name.
    iterations : int
        Steps taken.
    end_time_s : float
        Time of the last step, seconds (``sim_time_s`` or ``run_time_s`` in the JSON).
    clock : {"sim", "run"}
        Whether the time is simulated or real.
    rate_hz : float
        The configured loop rate.
    pace : Mapping
        The achieved rate and latencies (:meth:`~hbvs.runtime.pace.Pace.summary`).
    wall_time_s : float
        Wall-clock duration of the loop, seconds.
    state : Mapping
        The controller's :meth:`summary_state` (``case``, ``reversals`` and its own fields).
    sim : SimOutcome or None
        The truth, in a simulation.
    real : RealOutcome or None
        The estimate and frames, on real images.
    figures : tuple of str or None
        The figures written to the run folder, if any.
    """

    stop_reason: StopReason
    message: str
    signal: str | None
    robot_stop: str | None
    watchdog_stops: int
    controller: str
    iterations: int
    end_time_s: float
    clock: str
    rate_hz: float
    pace: Mapping[str, float | None]
    wall_time_s: float
    state: Mapping[str, Any] = field(default_factory=dict)
    sim: SimOutcome | None = None
    real: RealOutcome | None = None
    figures: tuple[str, ...] | None = None

    @property
    def converged(self) -> bool:
        """Whether the controller ended the run at the target."""
        return self.stop_reason.reached

    @property
    def case(self) -> Any:
        """The seed controller's case (1 or 2), ``None`` for the others."""
        return self.state.get("case")

    @property
    def reversals(self) -> Any:
        """Times the controller reversed, where it counts them."""
        return self.state.get("reversals")

    def with_figures(self, names: list[str]) -> RunSummary:
        """The same summary, naming the figures written."""
        return replace(self, figures=tuple(names))

    def as_dict(self) -> dict[str, Any]:
        """The ``summary.json`` of the run (a fresh dict)."""
        return dict(self._json)

    @cached_property
    def _json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "converged": self.converged,
            "stop_reason": self.stop_reason.value,
            "message": self.message,
            "signal": self.signal,
            "robot_stop": self.robot_stop,
            "watchdog_stops": self.watchdog_stops,
            "controller": self.controller,
            "case": self.case,
            "iterations": self.iterations,
            f"{self.clock}_time_s": self.end_time_s,
            "rate_hz": self.rate_hz,
            **self.pace,
            "reversals": self.reversals,
            "wall_time_s": self.wall_time_s,
        }
        out.update({k: v for k, v in self.state.items() if k not in out})
        for part in (self.sim, self.real):
            if part is not None:
                out.update(part.as_dict())
        if self.figures is not None:
            out["figures"] = list(self.figures)
        return out

    def __getitem__(self, key: str) -> Any:
        return self._json[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._json)

    def __len__(self) -> int:
        return len(self._json)


def run_summary(
    result: RunResult,
    controller: Controller,
    config: SimConfig,
    wall_s: float,
    *,
    clock: str = "run",
    sim: SimOutcome | None = None,
    real: RealOutcome | None = None,
) -> RunSummary:
    """The summary of a run that ended with ``result``.

    Parameters
    ----------
    result : RunResult
        How the loop ended.
    controller : Controller
        The controller of the run (its :meth:`summary_state` is included).
    config : SimConfig
        The resolved configuration.
    wall_s : float
        Wall-clock duration of the loop, seconds.
    clock : {"run", "sim"}
        Names the end time ``run_time_s`` (real time) or ``sim_time_s`` (simulated time).
    sim, real : SimOutcome or RealOutcome, optional
        What the simulation or the real run adds.
    """
    return RunSummary(
        stop_reason=result.stop_reason,
        message=result.message,
        signal=signal_name(result.signal) if result.signal is not None else None,
        robot_stop=result.robot_stop,
        watchdog_stops=result.watchdog_stops,
        controller=config.controller.resolved,
        iterations=result.iterations,
        end_time_s=result.t_end_s,
        clock=clock,
        rate_hz=config.loop.rate_hz,
        pace=result.pace.summary() if result.pace is not None else {},
        wall_time_s=wall_s,
        state={"case": None, "reversals": None, **controller.summary_state()},
        sim=sim,
        real=real,
    )


def estimated_pose(m: Measurement | None, d_hat_m: float) -> Pose | None:
    """The pose estimate of ``m`` in metres (scaled by the controller's wall distance), if any."""
    if m is None or m.pose_scaled is None:
        return None
    return m.pose_scaled.in_metres(d_hat_m)
