"""The loop every run goes through: sensor -> controller -> drive, observed step by step.

Time is explicit: step ``k`` happens at ``t = k * period_s``; the command computed at step ``k``
reaches the wheels at step ``k + delay_samples`` (the robot stands still until the first one
arrives) and is held for one period. Each step is emitted once, as a frozen
:class:`~hbvs.runtime.step.Step`, to the observers (the run log, recorders, the status line).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Protocol

from hbvs.config.sections import LoopConfig
from hbvs.control.base import Command, Controller, Status
from hbvs.core.errors import InputError, RobotError, SourceEnded
from hbvs.core.geometry import Pose
from hbvs.core.measurement import Measurement
from hbvs.runtime.clock import WALL_CLOCK, Clock
from hbvs.runtime.pace import Pace
from hbvs.runtime.shutdown import (
    deferred_signals,
    describe_signal,
    interrupt_signal,
    stop_on_signal,
    stop_robot,
)
from hbvs.runtime.step import Seeing, Sensor, Step, StepObserver, sense
from hbvs.runtime.watchdog import Watchdog


class Drive(Protocol):
    """Anything that moves a robot: the simulator's unicycle, an e-puck, a dry run.

    A drive may say it carries nothing out with a ``commands`` attribute that is ``False``
    (another driver moves the robot while hbvs listens, as
    :class:`~hbvs.robot.listening.ListeningDrive`): the watchdog then never stops the robot
    under that driver, since no command of hbvs's can go stale; the run's end still stops it.
    """

    def limit(self, v: float, w: float) -> tuple[float, float]:
        """The command the robot can carry out."""
        ...

    def apply(self, v: float, w: float, dt: float) -> tuple[float, float]:
        """Drive at ``(v, w)`` for the next ``dt`` seconds; returns the ``(v, w)`` the wheels
        were actually set to (after the robot's own clamping and step resolution), m/s, rad/s.
        """
        ...

    def stop(self) -> bool | None:
        """Stop the robot now; ``True`` when the robot confirmed it, ``None`` if it cannot."""
        ...

    def truth(self) -> Pose | None:
        """The true pose where known (simulation), else ``None``."""
        ...


@dataclass(frozen=True)
class LoopTiming:
    """Timing of a run.

    Attributes
    ----------
    period_s : float
        Sample period, seconds.
    delay_samples : int
        Commands reach the wheels this many samples after they are computed.
    duration_s : float
        The run ends at this time if nothing else ended it.
    lost_timeout_s : float
        The run ends with ``target lost`` after this long without a valid measurement.
    realtime : bool
        Pace the loop by the wall clock (a real robot): ``t`` is the time since the start and
        each step waits for its slot; otherwise time is simulated (``t = k period_s``).
    watchdog_s : float
        In real time, the robot is stopped when no step completes for this long (a camera that
        hangs, a stalled estimator).
    min_rate_hz : float
        In real time, the run ends ``too slow`` when it runs slower than this (0: never).
    """

    period_s: float = 0.1
    delay_samples: int = 1
    duration_s: float = 60.0
    lost_timeout_s: float = 2.0
    realtime: bool = False
    watchdog_s: float = 1.0
    min_rate_hz: float = 0.0

    @classmethod
    def from_config(cls, loop: LoopConfig, *, realtime: bool = False) -> LoopTiming:
        """The timing of a ``[loop]`` table; real-time runs act on commands at once."""
        return cls(
            1.0 / loop.rate_hz,
            0 if realtime else loop.delay_samples,
            loop.duration_s,
            loop.lost_timeout_s,
            realtime,
            min_rate_hz=loop.min_rate_hz,
        )


class StopReason(StrEnum):
    """How a run ended (the ``stop_reason`` of its summary)."""

    CONVERGED = "converged"
    """The controller's stop rule fired."""
    AT_TARGET = "at target"
    """The robot was at the target at the start."""
    FAILED = "failed"
    """The controller could not go on (or gave a command that is not a finite number)."""
    TARGET_LOST = "target lost"
    """No valid measurement for ``lost_timeout_s``."""
    TIME_LIMIT = "time limit"
    """``duration_s`` passed."""
    INTERRUPTED = "interrupted"
    """The user stopped the run: Ctrl-C, SIGTERM or SIGHUP (``RunResult.signal`` says which)."""
    CAMERA_LOST = "camera lost"
    """The image source failed."""
    ROBOT_LOST = "robot lost"
    """The link to the robot failed."""
    END_OF_FRAMES = "end of frames"
    """A recording came to its end."""
    TOO_SLOW = "too slow"
    """A real run fell below ``[loop] min_rate_hz``: the robot was stopped rather than shake."""

    @property
    def reached(self) -> bool:
        """Whether the controller ended the run at the target."""
        return self in (StopReason.CONVERGED, StopReason.AT_TARGET)

    @property
    def fault(self) -> bool:
        """Whether a fault ended the run (the camera or the robot link was lost, the machine
        too slow): exit 1.
        """
        return self in (StopReason.CAMERA_LOST, StopReason.ROBOT_LOST, StopReason.TOO_SLOW)


@dataclass(frozen=True)
class RunResult:
    """How a run ended.

    Attributes
    ----------
    iterations : int
        Steps taken (measurements processed).
    t_end_s : float
        Time of the last step, seconds.
    stop_reason : StopReason
        How the run ended.
    message : str
        Detail for the user.
    last_command : Command or None
        The controller's last command.
    signal : int or None
        The stop signal that ended the run (``interrupted``), if any.
    robot_stop : str or None
        How the final stop went (:func:`~hbvs.runtime.shutdown.stop_robot`): ``confirmed``,
        ``sent``, ``not confirmed`` or ``failed: ...``.
    watchdog_stops : int
        Times the watchdog stopped the robot during the run (a step that took longer than
        ``watchdog_s``; the next command drove it again).
    pace : Pace or None
        The periods and latencies the run achieved.
    """

    iterations: int
    t_end_s: float
    stop_reason: StopReason
    message: str
    last_command: Command | None
    signal: int | None = None
    robot_stop: str | None = None
    watchdog_stops: int = 0
    pace: Pace | None = None


_REASONS = {
    Status.CONVERGED: StopReason.CONVERGED,
    Status.AT_TARGET: StopReason.AT_TARGET,
    Status.FAILED: StopReason.FAILED,
    Status.LOST: StopReason.TARGET_LOST,
}


def safe_command(
    command: Command, limit: Callable[[float, float], tuple[float, float]]
) -> tuple[tuple[float, float], str]:
    """What may reach the wheels for a command: ``((v, w), problem)``.

    A command that is not ``running`` gives ``(0, 0)``; a running one is limited by ``limit``
    (the drive's wheel limit). A command that is not a finite number, before or after the limit,
    gives ``(0, 0)`` and a ``problem`` saying so (empty otherwise).
    """
    if command.status is not Status.RUNNING:
        return (0.0, 0.0), ""
    v, w = command.v, command.w
    if not (_finite(v) and _finite(w)):
        return (0.0, 0.0), (
            f"the controller gave a command that is not a finite number (v {v!r} m/s, "
            f"w {w!r} rad/s): the robot was stopped"
        )
    lv, lw = limit(v, w)
    if not (_finite(lv) and _finite(lw)):
        return (0.0, 0.0), (
            f"the wheel limit turned (v {v!r}, w {w!r}) into ({lv!r}, {lw!r}), not finite: "
            "the robot was stopped"
        )
    return (float(lv), float(lw)), ""


def controller_command(controller: Controller, m: Measurement) -> Command:
    """``controller.update(m)``; a controller that cannot compute a number from the measurement
    (an overflow, a division by zero, a math domain error) gives a ``failed`` stop saying so.
    """
    try:
        return controller.update(m)
    except (ArithmeticError, ValueError) as exc:
        return Command.stop(
            Status.FAILED,
            f"the controller could not compute a command from this measurement "
            f"({type(exc).__name__}: {exc}): the robot was stopped",
        )


def _finite(x: object) -> bool:
    try:
        return math.isfinite(x)  # type: ignore[arg-type]
    except TypeError:
        return False


@dataclass
class _State:
    """What the loop carries from step to step."""

    pending: deque[tuple[float, float]]
    k: int = 0
    steps: int = 0  # steps whose measurement reached the controller (and the log)
    t: float = 0.0
    command: Command | None = None
    lost_since: float | None = None
    pace: Pace = field(default_factory=Pace)


def run_loop(
    sensor: Sensor | Seeing,
    controller: Controller,
    drive: Drive,
    timing: LoopTiming,
    observers: Sequence[StepObserver] = (),
    clock: Clock = WALL_CLOCK,
) -> RunResult:
    """Run until the controller ends the run, the target is lost, or time runs out.

    Each step is shown to every observer, in order, as one :class:`~hbvs.runtime.step.Step`
    (before its command is applied). In real time, ``clock`` paces the loop and times the
    watchdog (a :class:`~hbvs.runtime.clock.ManualClock` runs real-time logic without waiting).

    The drive is stopped however the loop ends (:func:`~hbvs.runtime.shutdown.stop_robot`),
    including on an exception (which propagates) and on Ctrl-C, SIGTERM or SIGHUP (which end the
    run with ``interrupted`` and the signal). Under a
    :class:`~hbvs.runtime.shutdown.SignalGuard` a stop signal also stops the drive at once,
    from another thread. Every command that reaches the drive is finite and within its limit.
    """
    state = _State(deque([(0.0, 0.0)] * timing.delay_samples))
    state.pace = Pace(timing.min_rate_hz if timing.realtime else 0.0)
    loop = _Loop(sensor, controller, drive, timing, tuple(observers), clock, clock.now())
    if timing.realtime:
        loop.dog = Watchdog(timing.watchdog_s, lambda: stop_robot(drive), clock)
    result: RunResult | None = None
    with stop_on_signal(drive):
        try:
            while result is None:
                result = _step(state, loop)
        except KeyboardInterrupt as exc:
            signum = interrupt_signal(exc)
            message = f"interrupted by {describe_signal(signum)}"
            result = RunResult(
                state.steps, state.t, StopReason.INTERRUPTED, message, state.command, signum
            )
        finally:
            with deferred_signals():  # the stop is sent whole; a signal now is raised after it
                if loop.dog is not None:
                    loop.dog.close()
                stopped = stop_robot(drive)
    watchdog_stops = loop.dog.fires if loop.dog else 0
    return replace(result, robot_stop=stopped, watchdog_stops=watchdog_stops, pace=state.pace)


@dataclass
class _Loop:
    """What a run's steps share: its parts, its clock and the time it started."""

    sensor: Sensor | Seeing
    controller: Controller
    drive: Drive
    timing: LoopTiming
    observers: tuple[StepObserver, ...]
    clock: Clock
    t0: float
    dog: Watchdog | None = None


def _ending(
    s: _State, t: float, timing: LoopTiming, m: Measurement, command: Command, problem: str | None
) -> RunResult | None:
    """The result that ends the run after this step's command, or ``None`` to drive on."""
    if problem:
        return RunResult(s.k + 1, t, StopReason.FAILED, problem, command)
    if command.status.terminal:
        return RunResult(s.k + 1, t, _REASONS[command.status], command.message, command)
    # the loss timer runs while the controller holds for want of a measurement (a controller
    # that searches keeps the run alive and ends it itself, with Status.LOST)
    holding = not m.valid and command.status is Status.HOLD
    s.lost_since = (t if s.lost_since is None else s.lost_since) if holding else None
    if s.lost_since is not None and t - s.lost_since >= timing.lost_timeout_s:
        message = f"no valid measurement for {t - s.lost_since:.3g} s: {m.reason}"
        return RunResult(s.k + 1, t, StopReason.TARGET_LOST, message, command)
    return None


def _step(s: _State, run: _Loop) -> RunResult | None:
    """One step of the loop; the result that ends the run, or ``None`` to go on."""
    timing, drive = run.timing, run.drive
    dt = timing.period_s
    last_t = s.t  # the time of the last step (the run's end, if its time is up now)
    s.t = t = run.clock.now() - run.t0 if timing.realtime else s.k * dt
    if t > timing.duration_s + 1e-9:
        message = f"no convergence within {timing.duration_s:g} s"
        message += s.pace.slowness(1.0 / dt) if timing.realtime else ""
        return RunResult(s.k, last_t, StopReason.TIME_LIMIT, message, s.command)
    t_sense = time.perf_counter()
    try:
        sight = sense(run.sensor, t)
    except SourceEnded as exc:
        return RunResult(s.k, t, StopReason.END_OF_FRAMES, str(exc), s.command)
    except InputError as exc:
        return RunResult(s.k, t, StopReason.CAMERA_LOST, f"camera lost: {exc}", s.command)
    m = sight.measurement
    if timing.delay_samples:  # the command of this image acts that many samples later
        m = m.with_latency(m.latency_s + timing.delay_samples * dt)
    if slow := s.pace.step(t, m.latency_s):
        return RunResult(s.k, t, StopReason.TOO_SLOW, slow, s.command)
    t_control = time.perf_counter()
    command = s.command = controller_command(run.controller, m)
    t_done = time.perf_counter()
    commanded, problem = safe_command(command, drive.limit)
    s.pending.append(commanded)
    due = s.pending.popleft()
    if command.status is not Status.RUNNING or problem:
        s.pending = deque([(0.0, 0.0)] * timing.delay_samples)
        due = (0.0, 0.0)
    truth = drive.truth()  # the pose of this step's image, before the wheels move on
    end = _ending(s, t, timing, m, command, problem)
    timings = {**m.timings, "sense": t_control - t_sense, "control": t_done - t_control}

    def emit(applied: tuple[float, float]) -> None:
        image, estimate = sight.image, sight.estimate
        step = Step(s.k, t, m, command, commanded, applied, image, estimate, truth, timings)
        with deferred_signals():  # a step is counted and recorded whole, or not at all
            s.steps = s.k + 1
            for observer in run.observers:
                observer.step(step)

    if end is None:
        try:
            applied = drive.apply(*due, dt)
        except RobotError as exc:  # what the wheels do now is unknown
            applied = (math.nan, math.nan)
            end = RunResult(s.k + 1, t, StopReason.ROBOT_LOST, str(exc), command)
        except BaseException:  # a signal while sending: the step is logged, then it stops
            emit((math.nan, math.nan))
            raise
    else:
        applied = (0.0, 0.0)  # a run that ends here is stopped by the caller
    emit(applied)
    if end is not None:
        return end
    s.k += 1
    if run.dog is not None:
        # the next step's slot, or the end of the run's time if that comes first (a slow loop
        # must not hold its last command a whole period past duration_s)
        now = run.clock.now()
        end_s = run.t0 + timing.duration_s + 1e-3
        wait = max(0.0, min(run.t0 + s.k * dt, end_s) - now)
        if due == (0.0, 0.0) or not getattr(run.drive, "commands", True):
            run.dog.disarm()  # standing still, or another driver's motion: nothing to watch
        else:
            run.dog.kick(grace_s=wait)
        run.clock.sleep(wait)
    return None
