"""Observers of a run: recorders (ROS 2 bags, Rerun files) that see every step as it happens.

An observer is told once what the run is (:class:`RunInfo`: the configuration, the camera, the
target image), then sees each step (:class:`StepView`: the measurement, the command, what was
sent to the wheels, the camera image and the front end's estimate where there is one, the true
pose in simulation), and is closed however the run ends. Simulated and real runs hand observers
the same records, so a recorder works for both.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from hbvs.config import SimConfig
from hbvs.control.base import Command, Status
from hbvs.core.camera import Camera
from hbvs.core.geometry import Pose
from hbvs.core.measurement import Measurement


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
        Whether the run is a simulation (``StepView.truth`` is then the true pose).
    """

    config: SimConfig
    camera: Camera
    target_image: np.ndarray | None
    simulated: bool


@dataclass(frozen=True)
class StepView:
    """One step of a run, as its observers see it.

    Attributes
    ----------
    k : int
        Step number.
    t : float
        Time of the step (of its image), seconds.
    measurement : Measurement
        What the front end measured.
    command : Command
        What the controller asked for.
    sent : tuple of float
        ``(v, w)`` sent to the wheels this step (limited; zero unless running), m/s and rad/s.
    image : numpy.ndarray or None
        The camera image of the step, where there is one.
    estimate : Any
        The front end's :class:`~hbvs.vision.interpret.Estimate` (matches, fit), or ``None``.
    truth : Pose or None
        The true pose (simulation only).
    """

    k: int
    t: float
    measurement: Measurement
    command: Command
    sent: tuple[float, float]
    image: np.ndarray | None
    estimate: Any
    truth: Pose | None


class Observer(Protocol):
    """A recorder of runs."""

    def start(self, run: RunInfo) -> None:
        """The run begins."""
        ...

    def step(self, view: StepView) -> None:
        """One step happened."""
        ...

    def close(self) -> None:
        """The run ended (however it ended): finish the recording."""
        ...


class Watched:
    """A sensor whose last measurement is kept (for the observers)."""

    def __init__(self, sensor: Any) -> None:
        self.sensor = sensor
        self.last: Measurement | None = None

    def measure(self, t: float) -> Measurement:
        """The wrapped sensor's measurement, kept."""
        self.last = self.sensor.measure(t)
        return self.last


def observing(
    observers: Sequence[Observer],
    sensor: Any,
    limit: Callable[[float, float], tuple[float, float]],
    truth: Callable[[], Pose | None],
) -> tuple[Watched, Callable[[int, float, Command], None]]:
    """The sensor to give the loop, and a step hook that shows each step to the observers.

    The step's image and estimate are the sensor's ``last_image`` and ``last_estimate`` where
    it keeps them; ``limit`` is the drive's wheel limit, ``truth`` its true pose.
    """
    watched = Watched(sensor)

    def hook(k: int, t: float, command: Command) -> None:
        m = watched.last if watched.last is not None else Measurement.invalid(t, "no frame")
        moving = command.status is Status.RUNNING
        sent = limit(command.v, command.w) if moving else (0.0, 0.0)
        image = getattr(sensor, "last_image", None)
        estimate = getattr(sensor, "last_estimate", None)
        view = StepView(k, t, m, command, sent, image, estimate, truth())
        for observer in observers:
            observer.step(view)

    return watched, hook


def start_observers(observers: Sequence[Observer], info: RunInfo) -> None:
    """Tell every observer what the run is; if one fails, all are closed before it is raised.

    A run that cannot record as asked does not start, and leaves no recorder half open.
    """
    try:
        for observer in observers:
            observer.start(info)
    except BaseException:
        close_all(observers)
        raise


def close_all(observers: Sequence[Observer]) -> None:
    """Close every observer, even when one of them fails (the first failure is raised)."""
    error: BaseException | None = None
    for observer in observers:
        try:
            observer.close()
        except Exception as exc:  # every observer must get its close
            error = error or exc
    if error is not None:
        raise error
