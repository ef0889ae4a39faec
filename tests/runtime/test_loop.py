"""The loop: timing, safety stops, what happens when the sensor fails or the user interrupts."""

from __future__ import annotations

import numpy as np
import pytest

from hbvs.control.base import Command, Status
from hbvs.core.measurement import Measurement
from hbvs.record.runlog import RunLog, read_log
from hbvs.runtime.loop import LoopTiming, run_loop


class FakeDrive:
    def __init__(self):
        self.applied: list[tuple[float, float, float]] = []
        self.stops = 0

    def limit(self, v, w):
        return min(v, 0.1), w

    def apply(self, v, w, dt):
        self.applied.append((v, w, dt))
        return v, w

    def stop(self):
        self.stops += 1

    def truth(self):
        return None


class ConstantController:
    name = "constant"
    telemetry_fields = ("n",)

    def __init__(self, finish_at: int | None = None):
        self.n = 0
        self.finish_at = finish_at

    def reset(self):
        self.n = 0

    def update(self, m):
        self.n += 1
        if not m.valid:
            return Command.stop(Status.HOLD, m.reason)
        if self.finish_at is not None and self.n >= self.finish_at:
            return Command.stop(Status.CONVERGED, "done")
        return Command(0.5, 0.2, Status.RUNNING, "", {"n": self.n})


class ScriptedSensor:
    """Valid until ``lose_at``; raises at ``raise_at`` (an exception type)."""

    def __init__(self, lose_at=None, raise_at=None, exc=RuntimeError):
        self.k = 0
        self.lose_at, self.raise_at, self.exc = lose_at, raise_at, exc
        self.times: list[float] = []

    def measure(self, t):
        self.times.append(t)
        self.k += 1
        if self.raise_at is not None and self.k > self.raise_at:
            raise self.exc("camera unplugged")
        if self.lose_at is not None and self.k > self.lose_at:
            return Measurement.invalid(t, "too few matches")
        return Measurement(t=t, valid=True, H=np.eye(3))


def test_explicit_timing_and_limits():
    drive = FakeDrive()
    sensor = ScriptedSensor()
    res = run_loop(sensor, ConstantController(finish_at=5), drive, LoopTiming(0.25, 0, 60, 2))
    assert res.stop_reason == "converged"
    assert res.iterations == 5
    assert sensor.times == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert drive.applied == [(0.1, 0.2, 0.25)] * 4  # limited, and held one period each
    assert drive.stops >= 1


def test_target_lost_ends_after_the_timeout_with_the_robot_stopped():
    drive = FakeDrive()
    res = run_loop(
        ScriptedSensor(lose_at=3), ConstantController(), drive, LoopTiming(0.1, 1, 60, 1.0)
    )
    assert res.stop_reason == "target lost"
    assert "too few matches" in res.message
    assert res.t_end_s == pytest.approx(0.3 + 1.0)
    # from the first lost frame on, only zero commands reach the wheels
    assert all(v == 0 and w == 0 for v, w, _ in drive.applied[3:])
    assert drive.stops >= 1


def test_an_exception_stops_the_robot_and_keeps_the_log(tmp_path):
    drive = FakeDrive()
    log = RunLog(tmp_path / "log.csv", ("n",))
    with pytest.raises(RuntimeError, match="unplugged"):
        run_loop(
            ScriptedSensor(raise_at=4),
            ConstantController(),
            drive,
            LoopTiming(0.1, 0, 60, 1),
            [log],
        )
    assert drive.stops == 1
    rows = read_log(tmp_path / "log.csv")  # not closed, yet every row is on disk
    assert rows["step"] == ["0", "1", "2", "3"]
    assert rows["n"] == ["1", "2", "3", "4"]


def test_ctrl_c_ends_the_run_cleanly():
    drive = FakeDrive()
    res = run_loop(
        ScriptedSensor(raise_at=2, exc=KeyboardInterrupt),
        ConstantController(),
        drive,
        LoopTiming(0.1, 0, 60, 1),
    )
    assert res.stop_reason == "interrupted"
    assert drive.stops == 1


def test_time_limit():
    res = run_loop(ScriptedSensor(), ConstantController(), FakeDrive(), LoopTiming(0.5, 0, 2.0, 1))
    assert res.stop_reason == "time limit"
    assert res.iterations == 5  # t = 0, 0.5, ..., 2.0


class ScriptedController:
    """Returns the given commands in turn (the last one from then on)."""

    name = "scripted"
    telemetry_fields = ()

    def __init__(self, *commands):
        self.commands = list(commands)

    def reset(self):
        pass

    def update(self, m):
        c = self.commands.pop(0) if len(self.commands) > 1 else self.commands[0]
        if isinstance(c, BaseException):
            raise c
        return c


@pytest.mark.parametrize(
    "bad",
    [
        Command(float("nan"), 0.1),
        Command(0.1, float("inf")),
        Command(float("-inf"), float("nan")),
        Command("fast", 0.0),  # type: ignore[arg-type]
    ],
    ids=["nan v", "inf w", "both", "not a number"],
)
def test_a_non_finite_command_is_refused_the_robot_stopped_and_the_run_ends(bad, tmp_path):
    drive = FakeDrive()
    log = RunLog(tmp_path / "log.csv")
    res = run_loop(
        ScriptedSensor(),
        ScriptedController(Command(0.05, 0.1), Command(0.05, 0.1), bad),
        drive,
        LoopTiming(0.1, 0, 60, 1),
        [log],
    )
    assert res.stop_reason == "failed" and "not a finite number" in res.message
    assert "robot was stopped" in res.message
    assert drive.applied == [(0.05, 0.1, 0.1)] * 2  # the refused command never reached it
    assert drive.stops == 1 and res.robot_stop == "sent"
    rows = read_log(tmp_path / "log.csv")
    assert rows["v_cmd"][-1] == "0" and rows["status"][-1] == "running"


class NanLimitDrive(FakeDrive):
    def limit(self, v, w):
        return float("nan"), w


def test_a_drive_whose_limit_gives_nan_never_gets_it():
    drive = NanLimitDrive()
    res = run_loop(ScriptedSensor(), ConstantController(), drive, LoopTiming(0.1, 0, 60, 1))
    assert res.stop_reason == "failed" and "wheel limit" in res.message
    assert drive.applied == [] and drive.stops == 1


@pytest.mark.parametrize(
    "exc",
    [
        OverflowError("math range error"),
        ZeroDivisionError("division by zero"),
        ValueError("math domain error"),
    ],
)
def test_a_controller_that_cannot_compute_ends_the_run_as_failed(exc):
    drive = FakeDrive()
    res = run_loop(ScriptedSensor(), ScriptedController(exc), drive, LoopTiming(0.1, 0, 60, 1))
    assert res.stop_reason == "failed" and "could not compute a command" in res.message
    assert drive.applied == [] and drive.stops == 1


def test_an_interrupt_mid_step_counts_the_step_it_logged(tmp_path):
    """Ctrl-C (or a signal) during the drive's command: the logged step is counted."""

    class InterruptedDrive(FakeDrive):
        def apply(self, v, w, dt):
            done = super().apply(v, w, dt)
            if len(self.applied) == 3:
                raise KeyboardInterrupt
            return done

    log = RunLog(tmp_path / "log.csv")
    drive = InterruptedDrive()
    res = run_loop(ScriptedSensor(), ConstantController(), drive, LoopTiming(0.1, 0, 60, 1), [log])
    assert res.stop_reason == "interrupted" and res.signal == 2
    assert res.message == "interrupted by SIGINT (Ctrl-C)"
    assert res.iterations == len(read_log(tmp_path / "log.csv")["step"]) == 3
    assert drive.stops == 1


def test_a_real_time_loop_on_a_manual_clock_keeps_its_slots_without_sleeping():
    """Real-time pacing logic (slots, the watchdog, the time limit) with no real waiting."""
    import time

    from hbvs.runtime.clock import ManualClock

    clock, sensor, drive = ManualClock(100.0), ScriptedSensor(), FakeDrive()
    started = time.monotonic()
    res = run_loop(
        sensor, ConstantController(), drive, LoopTiming(0.5, 0, 20.0, 1, realtime=True), (), clock
    )
    assert time.monotonic() - started < 5.0  # 20 s of run time, no 20 s of waiting
    assert res.stop_reason == "time limit" and res.iterations == 41
    assert sensor.times == pytest.approx([0.5 * k for k in range(41)])
    assert drive.applied == [(0.1, 0.2, 0.5)] * 41 and drive.stops >= 1
    assert res.watchdog_stops == 0


class StallingSensor(ScriptedSensor):
    """Its third reading stalls 3 s of the clock (a hung camera), and waits for the watchdog's
    thread (checking every 25 ms of real time) to have fired, or half a second."""

    def __init__(self, clock, drive):
        super().__init__()
        self.clock, self.drive = clock, drive

    def measure(self, t):
        import time

        if self.k == 2:
            self.clock.advance(3.0)
            until = time.monotonic() + 0.5
            while self.drive.stops == 0 and time.monotonic() < until:
                time.sleep(0.01)
        return super().measure(t)


@pytest.mark.parametrize("listening", [False, True])
def test_the_watchdog_stops_a_stalled_loop_s_robot_unless_another_driver_moves_it(listening):
    """A loop that stalls is stopped by its watchdog mid-run; a drive that commands nothing
    (hbvs listening to a teleop) is not, since no command of hbvs's goes stale. Both end
    stopped."""
    from hbvs.runtime.clock import ManualClock

    clock, drive = ManualClock(100.0), FakeDrive()
    drive.commands = not listening
    timing = LoopTiming(0.5, 0, 4.0, 1, realtime=True, watchdog_s=0.1)
    res = run_loop(StallingSensor(clock, drive), ConstantController(), drive, timing, (), clock)
    assert res.watchdog_stops == (0 if listening else 1)
    assert drive.stops == (1 if listening else 2)  # the run's end stops it either way


def test_a_slow_loop_ends_at_its_duration_not_a_period_later():
    """A loop at 0.1 Hz with 2 s to run: one step, then its command is held until 2 s, not
    10 s (the next slot), and the run's end is its last step's time."""
    from hbvs.runtime.clock import ManualClock

    clock, sensor, drive = ManualClock(100.0), ScriptedSensor(), FakeDrive()
    timing = LoopTiming(10.0, 0, 2.0, 1, realtime=True)
    res = run_loop(sensor, ConstantController(), drive, timing, (), clock)
    assert res.stop_reason == "time limit" and res.iterations == 1
    assert clock.now() - 100.0 == pytest.approx(2.0, abs=0.01)
    assert res.t_end_s == pytest.approx(0.0) and drive.stops >= 1


def test_the_log_holds_what_the_drive_carried_out_beside_what_was_sent(tmp_path):
    """The step's applied command is the drive's own report (here halved, as a robot that
    rounds or clamps would), not the loop's guess; a run ends with the wheels at zero."""

    class HalvingDrive(FakeDrive):
        def apply(self, v, w, dt):
            super().apply(v, w, dt)
            return v / 2, w / 2

    log = RunLog(tmp_path / "log.csv", ("n",))
    timing = LoopTiming(0.1, 1, 60, 1)  # one sample of delay: the first step sends nothing yet
    run_loop(ScriptedSensor(), ConstantController(finish_at=4), HalvingDrive(), timing, [log])
    rows = read_log(tmp_path / "log.csv")
    assert [float(v) for v in rows["v_cmd"]] == [0.1, 0.1, 0.1, 0.0]
    assert [float(v) for v in rows["v"]] == [0.0, 0.05, 0.05, 0.0]
    assert [float(w) for w in rows["w"]] == [0.0, 0.1, 0.1, 0.0]
