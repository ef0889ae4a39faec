"""Clocks for the loop and its watchdog: the wall clock of real runs, or one a test moves."""

from __future__ import annotations

import threading
import time
from typing import Protocol


class Clock(Protocol):
    """What the real-time loop and the watchdog read and wait on (seconds)."""

    def now(self) -> float:
        """Monotonic time, seconds."""
        ...

    def sleep(self, seconds: float) -> None:
        """Wait ``seconds``."""
        ...


class WallClock:
    """The machine's monotonic clock (``time.monotonic``, ``time.sleep``)."""

    def now(self) -> float:
        """``time.monotonic()``, seconds."""
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        """``time.sleep(seconds)``."""
        time.sleep(seconds)


class ManualClock:
    """A clock that moves only when slept on or :meth:`advance` d: real-time logic, no waiting.

    Parameters
    ----------
    start : float
        The first reading, seconds.
    """

    def __init__(self, start: float = 0.0) -> None:
        self._t = float(start)
        self._lock = threading.Lock()

    def now(self) -> float:
        """The current reading, seconds."""
        with self._lock:
            return self._t

    def advance(self, seconds: float) -> None:
        """Move the clock on by ``seconds`` (>= 0)."""
        with self._lock:
            self._t += max(0.0, seconds)

    def sleep(self, seconds: float) -> None:
        """Return at once, the clock ``seconds`` later."""
        self.advance(seconds)


#: The clock real runs use.
WALL_CLOCK = WallClock()
