"""The loop's sensor on real images: a source (a camera, recorded frames, a bag) and the
estimator built on the target image.
"""

from __future__ import annotations

import time

from hbvs.core.imageio import check_image
from hbvs.core.measurement import Measurement
from hbvs.runtime.step import Sight
from hbvs.sources.camera import Source
from hbvs.vision.estimator import Estimate, Estimator


class CameraSensor:
    """A source and the estimator: the loop's sensor on real images.

    Parameters
    ----------
    source : Source
        Where images come from (a :class:`~hbvs.sources.camera.LatestFrame` for a live camera).
    estimator : Estimator
        The front end, built on the target image.
    """

    def __init__(self, source: Source, estimator: Estimator) -> None:
        self.source = source
        self.estimator = estimator
        self.last_estimate: Estimate | None = None
        self.frames = 0

    def sense(self, t: float) -> Sight:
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
        estimate = self.last_estimate = self.estimator.estimate(image, t)
        m = estimate.measurement.with_timings(capture=waited)
        # a live frame's age now: how long it waited for us, and the estimate's own time (a
        # recorded frame is as old as the replay wants: none)
        if received:
            m = m.with_latency(time.monotonic() - received)
        return Sight(m, image, estimate)

    def measure(self, t: float) -> Measurement:
        """The measurement of :meth:`sense`."""
        return self.sense(t).measurement
