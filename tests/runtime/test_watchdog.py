"""The watchdog: disarmed while the robot stands still, a grace for the loop's sleep, counted."""

from __future__ import annotations

import time

import pytest

from hbvs.runtime.watchdog import Watchdog


def _watch(timeout: float = 0.2):
    calls: list[float] = []
    return Watchdog(timeout, lambda: calls.append(time.monotonic())), calls


@pytest.mark.slow
def test_a_disarmed_watchdog_never_fires():
    dog, calls = _watch()
    try:
        time.sleep(0.6)  # three timeouts without a kick: it was never armed
        dog.kick()
        dog.disarm()
        time.sleep(0.6)
        assert calls == [] and dog.fires == 0
    finally:
        dog.close()


@pytest.mark.slow
def test_it_fires_once_per_missed_deadline_and_counts():
    dog, calls = _watch()
    try:
        dog.kick()
        time.sleep(0.6)
        assert len(calls) == 1 and dog.fired  # once, not every poll
        dog.kick()  # the loop went on: armed again
        assert not dog.fired
        time.sleep(0.6)
        assert len(calls) == 2 and dog.fires == 2
    finally:
        dog.close()


@pytest.mark.slow
def test_the_grace_covers_a_long_sleep():
    """A loop slower than the timeout (1 Hz against 1 s) sleeps its slot without a stop."""
    dog, calls = _watch(0.1)
    try:
        dog.kick(grace_s=1.0)
        time.sleep(0.3)
        assert calls == []  # 0.8 s before its deadline
        time.sleep(1.2)
        assert len(calls) == 1
    finally:
        dog.close()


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
