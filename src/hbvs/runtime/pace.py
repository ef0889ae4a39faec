"""The pace a run achieves: its period and latency, and whether it is too slow to drive.

A loop at 10 Hz on a free machine may run at 2 Hz on a busy one, and an image may be half a
second old when its command reaches the wheels. The controller adapts to what it gets (it
knows each measurement's latency and sees the period from the measurement times); below the
documented minimum rate (``[loop] min_rate_hz``) a real run stops the robot rather than let it
shake, and says so. The run's summary reports the achieved rate and latency.
"""

from __future__ import annotations

import math
import statistics
from collections import deque

#: Steps over which the achieved rate is judged against the minimum.
WINDOW = 8


class Pace:
    """Periods and latencies of a run.

    Parameters
    ----------
    min_rate_hz : float
        Below this rate (median over the last :data:`WINDOW` periods) the run is too slow;
        ``0`` checks nothing (simulation).
    """

    def __init__(self, min_rate_hz: float = 0.0) -> None:
        self.min_rate_hz = min_rate_hz
        self._t_prev: float | None = None
        self._recent: deque[float] = deque(maxlen=WINDOW)
        self.periods: list[float] = []
        self.latencies: list[float] = []

    def step(self, t: float, latency_s: float) -> str:
        """Count one step at time ``t``; why the run is too slow to go on, or ``""``."""
        if self._t_prev is not None and t > self._t_prev:
            period = t - self._t_prev
            self._recent.append(period)
            self.periods.append(period)
        self._t_prev = t
        if math.isfinite(latency_s):
            self.latencies.append(latency_s)
        if self.min_rate_hz <= 0 or len(self._recent) < WINDOW:
            return ""
        rate = 1.0 / statistics.median(self._recent)
        if rate >= self.min_rate_hz:
            return ""
        return (
            f"the loop runs at {rate:.2g} Hz, below the minimum {self.min_rate_hz:g} Hz "
            "([loop] min_rate_hz): the robot was stopped rather than let it shake; free the "
            "machine, lower the image size, or use the tracking front end"
        )

    def slowness(self, rate_hz: float) -> str:
        """What a slow loop did to the run, for the time limit's message (``""``: not slow).

        A loop well below its configured ``rate_hz``, or whose images are older than a period,
        makes the controller slow down for the dead time: its time limit then buys far less
        motion than on a free machine, and the message says so.
        """
        achieved = self.summary()
        rate, latency = achieved["achieved_rate_hz"], achieved["latency_median_s"]
        if rate is None or latency is None:
            return ""
        if rate >= 0.6 * rate_hz and latency <= 1.5 / rate_hz:
            return ""
        return (
            f" on a slow loop ({rate:.2g} Hz of the {rate_hz:g} configured, images "
            f"{latency:.2g} s old): the controller slowed down for the dead time; allow more "
            "time (--duration), or free the machine"
        )

    def summary(self) -> dict[str, float | None]:
        """Achieved rate (from the median period) and latency (median, 90th percentile)."""

        def pct(values: list[float], q: float) -> float | None:
            return statistics.quantiles(values, n=100)[q - 1] if len(values) > 1 else None

        median_period = statistics.median(self.periods) if self.periods else None
        return {
            "achieved_rate_hz": 1.0 / median_period if median_period else None,
            "latency_median_s": statistics.median(self.latencies) if self.latencies else None,
            "latency_p90_s": pct(self.latencies, 90),
        }
