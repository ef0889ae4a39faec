"""The watchdog: disarmed while the robot stands still, a grace for the loop's sleep, counted."""

from __future__ import annotations

import time

import pytest

from hbvs.runtime.clock import ManualClock
from hbvs.runtime.watchdog import Watchdog


def _watch(timeout: float = 0.2):
    """A watchdog on a manual clock, checked by hand: its logic without waiting."""
    clock, calls = ManualClock(), []
    dog = Watchdog(timeout, lambda: calls.append(clock.now()), clock, thread=False)
    return dog, calls, clock


def _wait(dog: Watchdog, clock: ManualClock, seconds: float, poll: float = 0.05) -> None:
    """Let ``seconds`` pass, checked every ``poll`` seconds as the thread does."""
    for _ in range(round(seconds / poll)):
        clock.advance(poll)
        dog.check()


def test_a_disarmed_watchdog_never_fires():
    dog, calls, clock = _watch()
    _wait(dog, clock, 0.6)  # three timeouts without a kick: it was never armed
    dog.kick()
    dog.disarm()
    _wait(dog, clock, 0.6)
    assert calls == [] and dog.fires == 0


def test_it_fires_once_per_missed_deadline_and_counts():
    dog, calls, clock = _watch()
    dog.kick()
    _wait(dog, clock, 0.6)
    assert len(calls) == 1 and dog.fired  # once, not every poll
    dog.kick()  # the loop went on: armed again
    assert not dog.fired
    _wait(dog, clock, 0.6)
    assert len(calls) == 2 and dog.fires == 2


def test_the_grace_covers_a_long_sleep():
    """A loop slower than the timeout (1 Hz against 1 s) sleeps its slot without a stop."""
    dog, calls, clock = _watch(0.1)
    dog.kick(grace_s=1.0)
    _wait(dog, clock, 0.3)
    assert calls == []  # 0.8 s before its deadline
    _wait(dog, clock, 1.2)
    assert len(calls) == 1


@pytest.mark.slow
def test_an_exception_in_the_stop_does_not_end_the_watch():
    fired = []

    def stop():
        fired.append(1)
        raise RuntimeError("link gone")

    dog = Watchdog(0.1, stop)
    try:
        dog.kick()
        time.sleep(0.4)
        dog.kick()
        time.sleep(0.4)
        assert len(fired) == 2
    finally:
        dog.close()


def test_on_a_manual_clock_the_deadline_is_exact_and_needs_no_waiting():
    from hbvs.runtime.clock import ManualClock

    clock, fired = ManualClock(), []
    dog = Watchdog(0.5, lambda: fired.append(clock.now()), clock, thread=False)
    assert not dog.check()  # disarmed: nothing to watch
    dog.kick(grace_s=0.25)
    clock.advance(0.75)
    assert not dog.check() and fired == []  # exactly at the deadline: not yet
    clock.advance(1e-6)
    assert dog.check() and fired == [pytest.approx(0.750001)]
    assert not dog.check() and dog.fires == 1  # once per deadline
    dog.kick()
    dog.disarm()
    clock.advance(10.0)
    assert not dog.check() and dog.fires == 1
    dog.close()
