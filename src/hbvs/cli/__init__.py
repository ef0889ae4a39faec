"""The ``hbvs`` command: one module per subcommand, one parser, one way to fail.

Errors a user can cause end in one line on stderr and a non-zero exit status, never a traceback:
2 for a malformed command line, 1 for anything else (a bad file or value, an unusable image, a
fault such as a lost camera or robot link). ``hbvs simulate`` and ``hbvs run`` exit 0 when the
robot reached the target and 3 when the run ended without it. A command ended by SIGINT
(Ctrl-C), SIGTERM or SIGHUP stops the robot, finishes what it writes (the log, the summary) and
exits ``128 + N`` (130, 143, 129) after one line on stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import warnings
from collections.abc import Iterator, Sequence

from hbvs import __version__
from hbvs.cli import (
    bench,
    calibrate,
    capture_target,
    config,
    drive,
    estimate,
    plot,
    repeat,
    replay,
    routes,
    run,
    simulate,
    sweep,
    teach,
)
from hbvs.cli.args import Parser, join_negative_values
from hbvs.cli.common import EXIT_NOT_REACHED
from hbvs.core.errors import HbvsError, HbvsWarning, UsageError
from hbvs.runtime.shutdown import SignalGuard, Signalled, interrupt_signal

__all__ = ["EXIT_NOT_REACHED", "build_parser", "main"]

#: The subcommands, in the order ``hbvs --help`` lists them.
COMMANDS = (
    simulate,
    estimate,
    calibrate,
    sweep,
    drive,
    capture_target,
    run,
    replay,
    teach,
    repeat,
    routes,
    bench,
    config,
    plot,
)


def build_parser() -> argparse.ArgumentParser:
    """The ``hbvs`` argument parser."""
    parser = Parser(
        prog="hbvs",
        description="Homography-based visual servoing for wheeled robots: simulate, estimate, "
        "calibrate, sweep, and run on a robot.",
    )
    parser.add_argument("--version", action="version", version=f"hbvs {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def _say(line: str) -> None:
    """One line on stderr; after a hang-up (no terminal left) the output goes to /dev/null."""
    try:
        print(line, file=sys.stderr, flush=True)
    except OSError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        for fd in (1, 2):
            os.dup2(devnull, fd)
        os.close(devnull)


def _os_error(exc: OSError) -> str:
    """An operating-system error as one line: what failed, and on what."""
    what = exc.strerror or str(exc) or type(exc).__name__
    on = f": {exc.filename}" if exc.filename else " (standard output or an open file)"
    return f"{what}{on}; what the run wrote before it is kept"


def _quiet_stdout() -> None:
    """Point standard output at /dev/null, so that the final flush at exit cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.close(devnull)
    except OSError:
        pass


@contextlib.contextmanager
def _warning_lines() -> Iterator[None]:
    """Show each :class:`HbvsWarning` as one line ``warning: MESSAGE`` on stderr (every one,
    unless ``-W`` options say otherwise); other warnings as Python shows them.
    """
    with warnings.catch_warnings():
        python_show = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None) -> None:
            if issubclass(category, HbvsWarning):
                _say("warning: " + " ".join(str(message).splitlines()))
            else:
                python_show(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        if not sys.warnoptions:
            warnings.simplefilter("always", HbvsWarning)
        yield


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hbvs`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(join_negative_values(sys.argv[1:] if argv is None else argv))
    name = f"hbvs {args.command}"
    try:
        return _run_command(args, name)
    except KeyboardInterrupt as exc:  # a second signal as the guard let go: the run had ended
        stop = exc if isinstance(exc, Signalled) else Signalled(interrupt_signal(exc))
        _say(f"{name}: {stop}")
        return stop.exit_status


def _run_command(args: argparse.Namespace, name: str) -> int:
    """The command under the signal guard; its exit status (see :func:`main`)."""
    with _warning_lines(), SignalGuard() as guard:
        try:
            code = int(args.func(args))
            if sys.stdout is not None:  # a buffered summary that cannot be written fails here
                sys.stdout.flush()
        except UsageError as exc:  # an option's value, found out of range after parsing
            _say(f"{name}: error: {exc} (see '{name} --help')")
            return 2
        except HbvsError as exc:
            _say(f"{name}: error: {exc}")
            return 1 if guard.received is None else 128 + guard.received
        except KeyboardInterrupt as exc:
            if not isinstance(exc, Signalled):
                exc = Signalled(guard.received or interrupt_signal(exc))
            _say(f"{name}: {exc}")
            return exc.exit_status
        except OSError as exc:
            if guard.received is not None:
                _say(f"{name}: {Signalled(guard.received)}")  # the terminal went with a SIGHUP
                return 128 + guard.received
            _say(f"{name}: error: {_os_error(exc)}")  # a write failed: stdout full, a disk
            _quiet_stdout()
            return 1
    if guard.received is not None:  # the command finished its run after the signal
        _say(f"{name}: {Signalled(guard.received)}")
        return 128 + guard.received
    return code
