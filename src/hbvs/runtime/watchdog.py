"""A watchdog thread: calls a function (stop the robot) when the loop stops kicking it."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable


class Watchdog:
    """Calls ``on_expire`` when a deadline set by :meth:`kick` passes (once per deadline).

    The watchdog starts disarmed (a robot that stands still needs no watching); each
    :meth:`kick` arms it until ``timeout`` seconds (plus a grace) from now, :meth:`disarm` stops
    watching until the next kick. ``fires`` counts the times it fired.

    Parameters
    ----------
    timeout : float
        Seconds a step may take, beyond its grace, before ``on_expire`` is called.
    on_expire : callable
        What to do (stop the robot); called from the watchdog's thread, exceptions ignored.
    """

    def __init__(self, timeout: float, on_expire: Callable[[], object]) -> None:
        self.timeout = timeout
        self.on_expire = on_expire
        self.fired = False
        self.fires = 0
        self._deadline: float | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="watchdog", daemon=True)
        self._thread.start()

    def kick(self, grace_s: float = 0.0) -> None:
        """A step completed: the next must complete within ``grace_s + timeout`` seconds."""
        self._deadline = time.monotonic() + max(0.0, grace_s) + self.timeout
        self.fired = False

    def disarm(self) -> None:
        """Stop watching (the robot stands still) until the next :meth:`kick`."""
        self._deadline = None

    def _run(self) -> None:
        while not self._stop.wait(self.timeout / 4):
            deadline = self._deadline
            if not self.fired and deadline is not None and time.monotonic() > deadline:
                self.fired = True
                self.fires += 1
                try:
                    self.on_expire()
                except Exception:
                    pass

    def close(self) -> None:
        """Stop watching."""
        self._stop.set()
        self._thread.join(timeout=1.0)
