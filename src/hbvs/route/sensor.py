"""Registering camera frames to a route's keys: the image registrar and the route's sensor."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.geometry import Pose
from hbvs.core.measurement import Measurement
from hbvs.route.progress import Phase, RouteProgress, choose_key
from hbvs.runtime.sensor import FrameReader, aged
from hbvs.runtime.step import Sight
from hbvs.vision.params import EstimatorParams
from hbvs.vision.tracking import make_estimator


@dataclass(frozen=True)
class Frame:
    """One camera frame: its time (s), image (8-bit grey, or ``None`` without images), in
    simulation the true pose, and from a live camera when it arrived (``time.monotonic()``, s).
    """

    t: float
    image: np.ndarray | None = None
    truth: Pose | None = None
    received: float | None = None


class LiveGrab:
    """Frames from a live camera for a route's loop (repeating, teaching), counted and checked
    (:class:`~hbvs.runtime.sensor.FrameReader`).

    Parameters
    ----------
    source : Source
        The camera (a :class:`~hbvs.sources.camera.LatestFrame` or a ROS 2 camera).
    camera : Camera
        The calibration: a frame of another size ends the run (camera lost).
    loop_hz : float
        The loop's rate: a camera that publishes slower is said once.
    """

    def __init__(self, source: Any, camera: Camera, loop_hz: float) -> None:
        self.reader = FrameReader(source, camera, loop_hz)

    @property
    def frames(self) -> int:
        """Frames read so far."""
        return self.reader.frames

    def __call__(self, t: float) -> Frame:
        """The latest frame at loop time ``t`` (s), with when it arrived."""
        image, received = self.reader.read()
        return Frame(t, image, None, received)


class FrameLike(Protocol):
    """A frame or a loop step: what registration needs of either."""

    t: float
    image: np.ndarray | None
    truth: Pose | None


class ImageRegistrar:
    """Registration through the vision front end: a key's view is an estimator built on its
    image (``[vision]`` settings), a frame is registered by estimating it.

    Parameters
    ----------
    camera : Camera
        The camera of the keys and frames.
    params : EstimatorParams
        The front end's settings.
    """

    def __init__(self, camera: Camera, params: EstimatorParams) -> None:
        self.camera = camera
        self.params = params

    def view(self, frame: FrameLike) -> Any:
        """An estimator on the frame's image."""
        if frame.image is None:
            raise ValueError("image registration needs frames with images")
        return make_estimator(frame.image, self.camera, self.params)

    def register(self, view: Any, frame: FrameLike) -> Measurement:
        """The frame's measurement against the key ``view`` was built on."""
        if frame.image is None:
            return Measurement.invalid(frame.t, "no image")
        return view.estimate(frame.image, frame.t).measurement


class Registrar(Protocol):
    """Registers frames to key frames (:class:`ImageRegistrar`, or the simulator's points)."""

    def view(self, frame: FrameLike) -> Any:
        """What a key keeps of its frame."""
        ...

    def register(self, view: Any, frame: FrameLike) -> Measurement:
        """The frame registered to a key's ``view`` (``H`` from the key to the frame)."""
        ...


class RouteSensor:
    """The route's sensor: a frame each step, registered to the key the progress names (while
    localising, to the keys in turn until a clear match, choosing among the matches by
    :func:`~hbvs.route.progress.choose_key`).

    Parameters
    ----------
    grab : callable
        ``grab(t) -> Frame``: the camera's frame at time ``t``.
    registrar : Registrar
        Registers frames to keys.
    views : sequence
        Each key's view, in route order (:meth:`Registrar.view`).
    progress : RouteProgress
        Which key to register to; the sensor sets ``measured``.
    s_keys : sequence of float
        Each key's place along the route, metres (to choose among keys that look alike,
        :func:`~hbvs.route.follow.choose_key`).
    home : optional
        The last key's view while homing (:func:`~hbvs.route.home_view.home_view`); ``None``:
        its view in ``views``.
    """

    def __init__(
        self,
        grab: Callable[[float], Frame],
        registrar: Registrar,
        views: Sequence[Any],
        progress: RouteProgress,
        s_keys: Sequence[float],
        home: Any = None,
    ) -> None:
        if len(views) != len(s_keys):
            raise ValueError("one view per key")
        self.grab = grab
        self.registrar = registrar
        self.views = list(views)
        self.progress = progress
        self.s_keys = list(s_keys)
        self.home = home
        self.registrations = 0
        #: A registration with this many inliers (and half the matches) ends a search.
        self.sure_inliers = 40

    def sense(self, t: float) -> Sight:
        """The frame at ``t`` registered to the key ahead (or to the best key)."""
        frame = self.grab(t)
        progress = self.progress
        if progress.phase is Phase.LOCALISE:
            found: dict[int, Measurement] = {}
            for j in self._search_order():
                m = self.registrar.register(self.views[j], frame)
                self.registrations += 1
                if m.valid:
                    found[j] = m
                    if m.inliers >= self.sure_inliers and m.inliers >= 0.5 * m.matches:
                        break  # a clear match, in the order the choice prefers: enough
            if found:
                candidates = [(j, m.inliers) for j, m in found.items()]
                progress.measured = choose_key(candidates, self.s_keys, progress.prefer_s)
                measurement = found[progress.measured]
            else:
                measurement = Measurement.invalid(t, "no key of the route matches")
        else:
            progress.measured = progress.ahead
            view = self.views[progress.ahead]
            if progress.phase is Phase.HOME and self.home is not None:
                view = self.home
            measurement = self.registrar.register(view, frame)
            self.registrations += 1
        # once registered: a full registration can take longer than a period
        return Sight(aged(measurement, frame.received), frame.image, None)

    def _search_order(self) -> list[int]:
        """The keys in the order localising tries them: along the route at the start, by
        distance from the last known place afterwards (a clear match ends the search, so a
        live loop localises in a few registrations, not one a key).
        """
        prefer = self.progress.prefer_s
        if prefer is None:
            return sorted(range(len(self.views)), key=lambda j: self.s_keys[j])
        return sorted(range(len(self.views)), key=lambda j: abs(self.s_keys[j] - prefer))

    def measure(self, t: float) -> Measurement:
        """The measurement of :meth:`sense`."""
        return self.sense(t).measurement
