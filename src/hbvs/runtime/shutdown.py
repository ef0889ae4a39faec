"""One way to stop: stop signals become one exception, and registered drives stop at once.

A run ends in many ways (its end, an exception, SIGINT, SIGTERM, SIGHUP, a lost camera or link,
the watchdog); every one of them goes through :func:`stop_robot`. In the main thread,
:class:`SignalGuard` turns the first SIGINT, SIGTERM or SIGHUP into :class:`Signalled` (a
``KeyboardInterrupt``, so code written for Ctrl-C handles all three) and, at the same moment, stops
every drive registered with :func:`stop_on_signal` from a thread of its own: the stop does not wait
for the main thread to finish what it is doing (an image being matched, a sleep, a frame being
awaited). Repeats of a stop signal are ignored while hbvs stops (SIGKILL still ends it).

    with SignalGuard() as guard:
        drive = ...
        with stop_on_signal(drive):
            ...                      # a signal here raises Signalled; drive.stop() is sent at once
        # after the block: 128 + guard.received is the exit status if a signal came

A signal that was ignored when the process started (``nohup``) stays ignored.
"""

from __future__ import annotations

import signal
import socket
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

#: The signals that stop hbvs: Ctrl-C, ``kill`` (systemd, ROS launch), a closed terminal or ssh
#: (SIGHUP only where the system has it).
STOP_SIGNALS: tuple[signal.Signals, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)

_WHY = {"SIGINT": "Ctrl-C", "SIGHUP": "hang-up: the terminal or ssh session closed"}


def signal_name(signum: int) -> str:
    """``SIGTERM`` for 15, and so on."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def describe_signal(signum: int) -> str:
    """The signal's name with what usually sends it: ``SIGINT (Ctrl-C)``."""
    name = signal_name(signum)
    why = _WHY.get(name)
    return f"{name} ({why})" if why else name


class Signalled(KeyboardInterrupt):
    """A stop signal, raised in the main thread.

    Parameters
    ----------
    signum : int
        The signal number (``signal.SIGTERM``, ...).
    detail : str
        What was done about it, for the one line the command prints.
    """

    def __init__(self, signum: int, detail: str = "") -> None:
        super().__init__(signum)
        self.signum = int(signum)
        self.detail = detail

    @property
    def exit_status(self) -> int:
        """``128 + signum``, the exit status of a command a signal ended."""
        return 128 + self.signum

    def __str__(self) -> str:
        text = f"interrupted by {describe_signal(self.signum)}"
        return f"{text}; {self.detail}" if self.detail else text


def interrupt_signal(exc: BaseException) -> int:
    """The signal behind an interrupt: its own for :class:`Signalled`, SIGINT for a Ctrl-C."""
    return exc.signum if isinstance(exc, Signalled) else int(signal.SIGINT)


class _Registry:
    """The drives a stop signal stops at once, and the guard in force."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.drives: list[Any] = []
        self.guard: SignalGuard | None = None

    def stop_all(self) -> None:
        with self.lock:
            drives = list({id(d): d for d in self.drives}.values())
        for drive in drives:
            try:
                drive.stop()
            except Exception:  # a stop must not end the thread that sends the others
                pass


_REGISTRY = _Registry()


@contextmanager
def stop_on_signal(drive: Any) -> Iterator[None]:
    """Within the block, a stop signal calls ``drive.stop()`` at once, from another thread.

    Any object with a thread-safe ``stop()`` will do (every :class:`~hbvs.runtime.loop.Drive`).
    Outside a :class:`SignalGuard` the registration has no effect.
    """
    with _REGISTRY.lock:
        _REGISTRY.drives.append(drive)
    try:
        yield
    finally:
        with _REGISTRY.lock:
            _REGISTRY.drives.remove(drive)


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


class SignalGuard:
    """Stop signals as :class:`Signalled` in the main thread, registered drives stopped at once.

    A context manager; it does nothing outside the main thread or inside another guard.

    Parameters
    ----------
    signals : sequence of int
        The signals to catch (default :data:`STOP_SIGNALS`).

    Attributes
    ----------
    received : int or None
        The first stop signal received, if any.
    repeats : int
        Stop signals received after the first one (ignored).
    """

    def __init__(self, signals: tuple[int, ...] = STOP_SIGNALS) -> None:
        self.signals = tuple(int(s) for s in signals)
        self.received: int | None = None
        self.repeats = 0
        self.active = False
        self._old: dict[int, Any] = {}
        self._defer = 0
        self._pending = False
        self._closing = False

    def __enter__(self) -> SignalGuard:
        if not _in_main_thread() or _REGISTRY.guard is not None:
            return self
        for s in self.signals:
            old = signal.getsignal(s)
            if old is signal.SIG_IGN:
                continue  # ignored on purpose by whoever started us (nohup)
            self._old[s] = old
            signal.signal(s, self._handle)
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_w.setblocking(False)
        self._old_wakeup = signal.set_wakeup_fd(self._wake_w.fileno(), warn_on_full_buffer=False)
        self._thread = threading.Thread(target=self._watch, name="stop-on-signal", daemon=True)
        self._thread.start()
        _REGISTRY.guard = self
        self.active = True
        return self

    def _handle(self, signum: int, frame: object) -> None:
        """The Python-level handler (main thread): raise once, ignore repeats."""
        if self.received is not None:
            self.repeats += 1
            return
        self.received = signum
        if self._defer > 0:
            self._pending = True
            return
        raise Signalled(signum)

    def _watch(self) -> None:
        """The stopping thread: woken by the C-level handler as the signal arrives."""
        while True:
            try:
                data = self._wake_r.recv(64)
            except OSError:
                return
            if self._closing or not data:
                return
            if any(b in self.signals for b in data):
                _REGISTRY.stop_all()

    def __exit__(self, *exc: object) -> None:
        if not self.active:
            return
        signal.set_wakeup_fd(self._old_wakeup)
        self._closing = True
        try:
            self._wake_w.send(b"\0")
        except OSError:
            pass
        # the watcher goes first, under the guard's own handlers: a second signal while it
        # ends is recorded, not raised inside this method (the previous handlers, restored
        # before, raised KeyboardInterrupt out of the join)
        self._thread.join(timeout=2.0)
        for s, old in self._old.items():
            signal.signal(s, old)
        self._wake_r.close()
        self._wake_w.close()
        _REGISTRY.guard = None
        self.active = False


def signal_received() -> int | None:
    """The stop signal received under the guard in force, if any."""
    guard = _REGISTRY.guard
    return guard.received if guard is not None else None


@contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold a stop signal back until the block ends (a stop being sent, a summary being written).

    A signal that arrives inside the block is raised as :class:`Signalled` when the block ends
    normally; if the block raises, its own exception goes on. Outside the main thread or
    without a guard, the block runs as it is.
    """
    guard = _REGISTRY.guard
    if guard is None or not _in_main_thread():
        yield
        return
    guard._defer += 1
    try:
        yield
    except BaseException:
        guard._defer -= 1
        raise
    guard._defer -= 1
    if guard._defer == 0 and guard._pending:
        guard._pending = False
        raise Signalled(guard.received or signal.SIGINT)


def stop_robot(drive: Any) -> str:
    """Stop a drive, never raising for it; say how it went.

    Returns
    -------
    str
        ``confirmed`` (the robot answered that it stopped), ``sent`` (a drive that cannot
        confirm, such as a dry run, a simulation or a ROS topic), ``not confirmed`` (no answer
        within the drive's bounded retries, or a lost link) or ``failed: REASON``.
    """
    try:
        with deferred_signals():
            answer = drive.stop()
    except Exception as exc:
        return f"failed: {exc}"
    if answer is True:
        return "confirmed"
    if answer is False:
        return "not confirmed"
    return "sent"


def detach_worker() -> None:
    """In a worker process: leave stop signals to the parent, which stops its workers itself.

    A pool initializer: a forked worker inherits the parent's handlers and its wake-up socket;
    a Ctrl-C at a terminal reaches every process of the group.
    """
    if _in_main_thread():
        signal.set_wakeup_fd(-1)
        for s in STOP_SIGNALS:
            signal.signal(s, signal.SIG_IGN)
