"""The step record: what the loop tells its observers, once per step, and nothing else.

The loop (:func:`~hbvs.runtime.loop.run_loop`) emits one frozen :class:`Step` per step to a list
of observers: the run log, the ROS 2 bag and Rerun writers, the video, the saved frames, the
progress bar and the status line all see the same record, in simulation and on a robot, so none
of them rebuilds what the loop had (the wheel-limited command, the true pose, the image).

A sensor that sees images says what it saw with :meth:`Seeing.sense`: the measurement, and the
camera image and the front end's estimate behind it; any other sensor only measures.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from hbvs.config import SimConfig
from hbvs.control.base import Command
from hbvs.core.camera import Camera
from hbvs.core.geometry import Pose
from hbvs.core.measurement import Measurement


@dataclass(frozen=True)
class Sight:
    """What a sensor saw at one step.

    Attributes
    ----------
    measurement : Measurement
        What the front end measured.
    image : numpy.ndarray or None
        The camera image behind it (``None`` for sensors without images, or a dropped frame).
    estimate : Any
        The front end's :class:`~hbvs.vision.interpret.Estimate` (matches, fit), or ``None``.
    """

    measurement: Measurement
    image: np.ndarray | None = None
    estimate: Any = None


class Sensor(Protocol):
    """Anything that turns the world (or a camera) into a measurement at time ``t`` (s)."""

    def measure(self, t: float) -> Measurement:
        """The measurement of this step."""
        ...


@runtime_checkable
class Seeing(Protocol):
    """A sensor that also hands out the image and estimate behind its measurement."""

    def sense(self, t: float) -> Sight:
        """The sight of this step."""
        ...


def sense(sensor: Sensor | Seeing, t: float) -> Sight:
    """One step's :class:`Sight` from any sensor (a measuring one sees no image)."""
    if isinstance(sensor, Seeing):
        return sensor.sense(t)
    return Sight(sensor.measure(t))  # type: ignore[union-attr]


@dataclass(frozen=True)
class Step:
    """One step of a run, as the loop emits it.

    Attributes
    ----------
    k : int
        Step number (from 0).
    t : float
        Time of the step (of its image), seconds: simulated, or since the start of a real run.
    measurement : Measurement
        What the front end measured (its latency includes the command delay).
    command : Command
        What the controller asked for.
    sent : tuple of float
        ``(v, w)`` sent toward the wheels this step: the command limited by the drive's wheel
        limits, zero unless running (the log's ``v_cmd``, ``w_cmd``), m/s and rad/s.
    applied : tuple of float
        ``(v, w)`` the wheels were set to from this step on, as the drive reports it
        (:meth:`~hbvs.runtime.loop.Drive.apply`): ``sent`` of ``delay_samples`` steps before,
        in the robot's whole steps per second and clamped by it; zero on the step that ends
        the run, ``nan`` when the link failed (the log's ``v``, ``w``), m/s and rad/s.
    image : numpy.ndarray or None
        The camera image of the step, where there is one.
    estimate : Any
        The front end's :class:`~hbvs.vision.interpret.Estimate`, or ``None``.
    truth : Pose or None
        The true pose in the target frame (simulation only), metres and radians.
    timings : Mapping[str, float]
        Seconds spent by stage: the front end's and the loop's (``sense``, ``control``).
    """

    k: int
    t: float
    measurement: Measurement
    command: Command
    sent: tuple[float, float]
    applied: tuple[float, float]
    image: np.ndarray | None = None
    estimate: Any = None
    truth: Pose | None = None
    timings: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class MapFrame:
    """The frame a run's poses are recorded in, when it is not the target's.

    A homing run's poses are the target's: the camera frame at the goal, in which the scaled
    pose measured at each step is a pose once multiplied by the wall-distance estimate. A route
    run measures against a new key every few steps; its poses are the route's (the taught
    odometry's frame), where the controller keeps its own estimate. Recorders (bags, Rerun) draw
    and write poses in this frame when a run names one.

    Attributes
    ----------
    name : str
        The frame's id (a bag's ``frame_id``), e.g. ``"route"``.
    estimate : callable
        ``estimate(step) -> Pose | None``: the controller's pose estimate at the step, in this
        frame (metres, radians), or ``None`` when it has none.
    truth : callable
        ``truth(pose) -> Pose``: a true pose (``Step.truth``, the simulator's frame) in this
        frame.
    lines : tuple of numpy.ndarray
        Polylines to draw on a map in this frame, each ``(N, 2)`` of ``x, z`` in metres (a
        route's taught path).
    """

    name: str
    estimate: Callable[[Step], Pose | None]
    truth: Callable[[Pose], Pose]
    lines: tuple[np.ndarray, ...] = ()


@dataclass(frozen=True)
class RunInfo:
    """What a run is, for its observers.

    Attributes
    ----------
    config : SimConfig
        The resolved configuration.
    camera : Camera
        The camera the images come from.
    target_image : numpy.ndarray or None
        The image taken at the goal (``None`` in the model and points fidelities).
    simulated : bool
        Whether the run is a simulation (``Step.truth`` is then the true pose).
    frame : MapFrame or None
        The frame of the run's poses when it is not the target's (a route run's).
    """

    config: SimConfig
    camera: Camera
    target_image: np.ndarray | None
    simulated: bool
    frame: MapFrame | None = None


class StepObserver(Protocol):
    """What the loop needs of an observer: it sees every step."""

    def step(self, step: Step) -> None:
        """One step happened."""
        ...


class Observer(StepObserver, Protocol):
    """A recorder of runs: told what the run is, shown every step, closed however it ends."""

    def start(self, run: RunInfo) -> None:
        """The run begins."""
        ...

    def close(self) -> None:
        """The run ended (however it ended): finish the recording."""
        ...
