"""The shutdown path: stop signals as one exception, drives stopped at once, deferred sections."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from hbvs.runtime.shutdown import (
    SignalGuard,
    Signalled,
    deferred_signals,
    describe_signal,
    signal_received,
    stop_on_signal,
    stop_robot,
)


class RecordingDrive:
    def __init__(self, answer=None, exc=None):
        self.stops: list[str] = []
        self.answer, self.exc = answer, exc

    def stop(self):
        self.stops.append(threading.current_thread().name)
        if self.exc is not None:
            raise self.exc
        return self.answer


def _kill_self(sig: int) -> None:
    os.kill(os.getpid(), sig)
    time.sleep(1.0)  # the handler raises during this sleep


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_stop_signal_is_raised_once_as_signalled_and_handlers_come_back(sig):
    before = signal.getsignal(sig)
    with SignalGuard() as guard:
        with pytest.raises(Signalled) as err:
            _kill_self(sig)
        assert isinstance(err.value, KeyboardInterrupt)  # Ctrl-C handling covers it
        assert err.value.signum == sig and err.value.exit_status == 128 + sig
        assert str(err.value) == f"interrupted by {describe_signal(sig)}"
        assert guard.received == sig and signal_received() == sig
        os.kill(os.getpid(), signal.SIGTERM)  # a repeat: ignored
        time.sleep(0.2)
        assert guard.repeats == 1
    assert signal.getsignal(sig) == before
    assert signal_received() is None


def test_a_repeat_signal_while_the_guard_lets_go_is_ignored():
    # the race a user met: a second Ctrl-C (a wrapper forwarding one) as the guard exits; the
    # previous handlers, restored before the watcher was joined, raised KeyboardInterrupt out of
    # __exit__ with a traceback
    before = signal.getsignal(signal.SIGINT)
    guard = SignalGuard()
    with pytest.raises(Signalled):
        with guard:
            join = guard._thread.join

            def join_under_a_signal(timeout=None):
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.2)  # the handler runs here, inside __exit__
                join(timeout)

            guard._thread.join = join_under_a_signal
            _kill_self(signal.SIGINT)
    assert guard.repeats == 1 and guard.received == signal.SIGINT
    assert signal.getsignal(signal.SIGINT) == before


def _signal_while_busy(*drives: RecordingDrive) -> None:
    """SIGTERM while the main thread is busy (the raise held back) until the drives stopped."""
    with pytest.raises(Signalled), deferred_signals():
        os.kill(os.getpid(), signal.SIGTERM)
        deadline = time.monotonic() + 5.0
        while not all(d.stops for d in drives) and time.monotonic() < deadline:
            time.sleep(0.01)


def test_registered_drives_are_stopped_at_once_from_another_thread():
    """The stop is sent while the main thread is still busy with something else."""
    drive, other = RecordingDrive(), RecordingDrive()
    with SignalGuard(), stop_on_signal(drive):
        _signal_while_busy(drive)
    assert drive.stops == ["stop-on-signal"]
    with SignalGuard(), stop_on_signal(other):  # once unregistered, a drive is left alone
        _signal_while_busy(other)
    assert drive.stops == ["stop-on-signal"] and other.stops == ["stop-on-signal"]


def test_a_failing_stop_does_not_keep_the_others_from_being_sent():
    bad, good = RecordingDrive(exc=RuntimeError("link gone")), RecordingDrive()
    with SignalGuard(), stop_on_signal(bad), stop_on_signal(good):
        _signal_while_busy(bad, good)
    assert bad.stops and good.stops


def test_a_deferred_section_finishes_before_the_signal_is_raised():
    done = []
    with SignalGuard() as guard:
        with pytest.raises(Signalled):
            with deferred_signals():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.3)
                done.append("the summary")
                with deferred_signals():  # nested: raised at the outermost end only
                    done.append("the figures")
                done.append("the log")
        assert done == ["the summary", "the figures", "the log"]
        assert guard.received == signal.SIGTERM


def test_a_deferred_section_that_fails_keeps_its_own_exception():
    with SignalGuard(), pytest.raises(ZeroDivisionError):
        with deferred_signals():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.2)
            raise ZeroDivisionError


def test_a_signal_ignored_at_start_stays_ignored():
    """``nohup`` ignores SIGHUP for its command: hbvs respects that."""
    old = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with SignalGuard() as guard:
            os.kill(os.getpid(), signal.SIGHUP)
            time.sleep(0.2)
            assert guard.received is None
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, old)


def test_outside_the_main_thread_the_guard_does_nothing():
    seen = {}

    def body():
        with SignalGuard() as guard:
            seen["active"] = guard.active
            with deferred_signals():
                seen["ran"] = True

    t = threading.Thread(target=body)
    t.start()
    t.join()
    assert seen == {"active": False, "ran": True}


@pytest.mark.parametrize(
    ("drive", "said"),
    [
        (RecordingDrive(answer=True), "confirmed"),
        (RecordingDrive(answer=False), "not confirmed"),
        (RecordingDrive(answer=None), "sent"),
        (RecordingDrive(exc=RuntimeError("no link")), "failed: no link"),
    ],
    ids=["confirmed", "not confirmed", "cannot confirm", "raises"],
)
def test_stop_robot_says_how_the_stop_went_and_never_raises(drive, said):
    assert stop_robot(drive) == said
    assert len(drive.stops) == 1
