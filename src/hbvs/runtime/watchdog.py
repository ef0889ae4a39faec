"""A watchdog: calls a function (stop the robot) when the loop stops kicking it."""

from __future__ import annotations

import threading
from collections.abc import Callable

from hbvs.runtime.clock import WALL_CLOCK, Clock


class Watchdog:
    """Calls ``on_expire`` when a deadline set by :meth:`kick` passes (once per deadline).

    The watchdog starts disarmed (a robot that stands still needs no watching); each
    :meth:`kick` arms it until ``timeout`` seconds (plus a grace) from now, :meth:`disarm` stops
    watching until the next kick. ``fires`` counts the times it fired. A thread calls
    :meth:`check` every ``timeout / 4`` seconds; without the thread (``thread=False``) the owner
    calls it, which with a :class:`~hbvs.runtime.clock.ManualClock` tests the logic without
    waiting.

    Parameters
    ----------
    timeout : float
        Seconds a step may take, beyond its grace, before ``on_expire`` is called.
    on_expire : callable
        What to do (stop the robot); called from the watchdog's thread, exceptions ignored.
    clock : Clock
        The time deadlines are read on (the wall clock by default).
    thread : bool
        Watch from a thread of its own (the default).
    """

    def __init__(
        self,
        timeout: float,
        on_expire: Callable[[], object],
        clock: Clock = WALL_CLOCK,
        *,
        thread: bool = True,
    ) -> None:
        self.timeout = timeout
        self.on_expire = on_expire
        self.clock = clock
        self.fired = False
        self.fires = 0
        self._deadline: float | None = None
        self._stop = threading.Event()
        self._thread = None
        if thread:
            self._thread = threading.Thread(target=self._run, name="watchdog", daemon=True)
            self._thread.start()

    def kick(self, grace_s: float = 0.0) -> None:
        """A step completed: the next must complete within ``grace_s + timeout`` seconds."""
        self._deadline = self.clock.now() + max(0.0, grace_s) + self.timeout
        self.fired = False

    def disarm(self) -> None:
        """Stop watching (the robot stands still) until the next :meth:`kick`."""
        self._deadline = None

    def check(self) -> bool:
        """Fire if the deadline has passed (once per deadline); whether it fired now."""
        deadline = self._deadline
        if self.fired or deadline is None or self.clock.now() <= deadline:
            return False
        self.fired = True
        self.fires += 1
        try:
            self.on_expire()
        except Exception:
            pass
        return True

    def _run(self) -> None:
        while not self._stop.wait(self.timeout / 4):
            self.check()

    def close(self) -> None:
        """Stop watching."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
