"""The loop's sensor on real images: a source (a camera, recorded frames, a bag) and the
estimator built on the target image.
"""

from __future__ import annotations

import statistics
import time
import warnings
from collections import deque
from collections.abc import Callable

import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.errors import HbvsWarning
from hbvs.core.imageio import check_image
from hbvs.core.measurement import Measurement
from hbvs.runtime.step import Sight
from hbvs.sources.camera import Source
from hbvs.sources.frame_tally import SLOW_FRACTION, slow_camera_message
from hbvs.vision.estimator import Estimate, Estimator


class FramePace:
    """How long the loop works between its frames: what it could run at if frames never kept
    it waiting.

    :meth:`read` times each read of the source; the time from one read's return to the next
    read's call is the loop's own (estimating, commanding, sleeping until its tick). A camera
    is only slower than the loop when it is slower than both the configured rate and this:
    a loop that overruns its period (a busy machine) meets a camera that keeps pace with it,
    and a camera driven in lockstep (a frame after each command) cannot publish faster.

    Parameters
    ----------
    window : int, optional
        The number of recent reads the median is over.
    clock : callable, optional
        The time in seconds (``time.monotonic``).
    """

    def __init__(self, window: int = 20, clock: Callable[[], float] = time.monotonic) -> None:
        self._own: deque[float] = deque(maxlen=window)
        self._returned: float | None = None
        self._clock = clock

    def read(self, source: Source) -> tuple[float, np.ndarray]:
        """``source.read()``, timed."""
        called = self._clock()
        if self._returned is not None:
            self.add(called - self._returned)
        try:
            return source.read()
        finally:
            self._returned = self._clock()

    def add(self, own_s: float) -> None:
        """Count one interval of the loop's own time between reads, seconds."""
        self._own.append(max(own_s, 0.0))

    def own_hz(self) -> float | None:
        """The rate the loop's own time allows (Hz): the median over the window; ``None``
        before three intervals or when they took no time.
        """
        if len(self._own) < 3:
            return None
        median = statistics.median(self._own)
        return 1.0 / median if median > 0 else None


def warn_if_slow(source: object, loop_hz: float, pace: FramePace | None = None) -> bool:
    """Warn (:class:`~hbvs.core.errors.HbvsWarning`) if ``source`` publishes slower than the loop.

    Only a source that counts its frames (a ROS 2 camera's ``tally``) can tell; the warning
    names the rate and what to do (:func:`~hbvs.sources.frame_tally.slow_camera_message`) when
    it is under :data:`~hbvs.sources.frame_tally.SLOW_FRACTION` of ``loop_hz`` (Hz) and, given
    the loop's ``pace``, of the rate its own time between frames allows (a loop slower than
    configured is not kept waiting by the camera). Returns whether it warned, so that callers
    say it once.
    """
    tally = getattr(source, "tally", None)
    if tally is None:
        return False
    rate = tally.rate_hz(time.monotonic())
    if rate is None or rate >= SLOW_FRACTION * loop_hz:
        return False
    own = pace.own_hz() if pace is not None else None  # only for a camera below the rate
    if own is not None and rate >= SLOW_FRACTION * own:
        return False  # the loop itself is that slow: the camera keeps pace with it
    warnings.warn(slow_camera_message(tally.topic, rate, loop_hz), HbvsWarning, 3)
    return True


class FrameReader:
    """Frames from a source, checked and counted: what every loop on a camera reads through.

    Each :meth:`read` is timed by :class:`FramePace`; the frame is checked
    (:func:`~hbvs.core.imageio.check_image`) and, given the calibration, its size (a frame of
    another size can never be used: the run ends at once, as camera lost, rather than holding
    every frame and searching); a source that counts its frames (a ROS 2 camera) and publishes
    slower than ``loop_hz`` is said once (:func:`warn_if_slow`).

    Parameters
    ----------
    source : Source
        Where images come from (a :class:`~hbvs.sources.camera.LatestFrame` for a live camera).
    camera : Camera or None
        The calibration whose image size each frame must have (``None``: not checked).
    loop_hz : float or None
        The rate of a real-time loop (``None``: no rate to compare the camera's with); may be
        set after construction.
    """

    def __init__(self, source: Source, camera: Camera | None, loop_hz: float | None) -> None:
        self.source = source
        self.camera = camera
        self.loop_hz = loop_hz
        self.frames = 0
        self.pace = FramePace()
        self._said_slow = False

    def read(self) -> tuple[np.ndarray, float | None]:
        """The next frame, checked, and when it arrived (``time.monotonic`` seconds; a live
        camera's, else ``None``); source errors and unusable frames raise
        :class:`~hbvs.core.errors.InputError`.
        """
        _, image = self.pace.read(self.source)
        received = getattr(self.source, "arrived_s", None)  # live cameras only
        image = check_image(image, "camera frame")
        if self.camera is not None:
            self.camera.check_image_size(image.shape[1], image.shape[0], "camera frame")
        self.frames += 1
        if not self._said_slow and self.loop_hz is not None:
            self._said_slow = warn_if_slow(self.source, self.loop_hz, self.pace)
        return image, received


def aged(measurement: Measurement, received: float | None) -> Measurement:
    """The measurement of a live frame with the frame's age now added to its latency: how long
    it waited to be read and the estimate's own time (call it once the estimate is made).
    ``received`` is when the frame arrived (``time.monotonic()`` seconds); ``None`` (a recorded
    or simulated frame, as old as the loop says) leaves it as it is.
    """
    if received is None:
        return measurement
    return measurement.with_latency(measurement.latency_s + time.monotonic() - received)


class CameraSensor:
    """A source and the estimator: the loop's sensor on real images.

    Parameters
    ----------
    source : Source
        Where images come from (a :class:`~hbvs.sources.camera.LatestFrame` for a live camera).
    estimator : Estimator
        The front end, built on the target image; a frame of another size than its camera's
        ends the run (:class:`FrameReader`).
    loop_hz : float, optional
        The rate of a real-time loop: a source that counts its frames (a ROS 2 camera) and
        publishes under :data:`~hbvs.sources.frame_tally.SLOW_FRACTION` of it gets one
        :class:`~hbvs.core.errors.HbvsWarning` saying so.
    """

    def __init__(self, source: Source, estimator: Estimator, loop_hz: float | None = None) -> None:
        self.reader = FrameReader(source, getattr(estimator, "camera", None), loop_hz)
        self.estimator = estimator
        self.last_estimate: Estimate | None = None

    @property
    def source(self) -> Source:
        """Where the images come from."""
        return self.reader.source

    @property
    def frames(self) -> int:
        """Frames read so far."""
        return self.reader.frames

    @property
    def loop_hz(self) -> float | None:
        """The real-time loop's rate the camera's is compared with (Hz), if any."""
        return self.reader.loop_hz

    @loop_hz.setter
    def loop_hz(self, hz: float | None) -> None:
        self.reader.loop_hz = hz

    def sense(self, t: float) -> Sight:
        """Read a frame and estimate; source errors (and unusable frames: ``None``, a wrong
        shape, dtype or size, see :class:`FrameReader`) propagate to the loop as
        :class:`~hbvs.core.errors.InputError`.
        """
        t0 = time.perf_counter()
        image, received = self.reader.read()
        waited = time.perf_counter() - t0
        estimate = self.last_estimate = self.estimator.estimate(image, t)
        m = estimate.measurement.with_timings(capture=waited)
        return Sight(aged(m, received), image, estimate)

    def camera_frames(self) -> dict | None:
        """The frames the source counted: published, received and lost (a ROS 2 camera), or
        expected and missing by their stamps (a bag); ``None`` when it counts none.
        """
        tally = getattr(self.source, "tally", None)
        if tally is not None:
            return tally.totals()
        gaps = getattr(self.source, "frame_gaps", None)
        return gaps().as_dict() if callable(gaps) else None

    def measure(self, t: float) -> Measurement:
        """The measurement of :meth:`sense`."""
        return self.sense(t).measurement
