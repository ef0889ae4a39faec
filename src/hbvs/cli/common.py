"""What the run commands share after parsing: exit codes, reports and the recorders."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

#: Exit status of a run that ended without reaching the target.
EXIT_NOT_REACHED = 3


def exit_status(summary: Mapping[str, Any]) -> int:
    """A real or replayed run's exit status: 0 converged, 1 a fault, 3 ended without the target."""
    from hbvs.runtime.loop import StopReason

    if summary["converged"]:
        return 0
    return 1 if StopReason(summary["stop_reason"]).fault else EXIT_NOT_REACHED


def report_real_run(summary: Any, run_dir: Path, as_json: bool, command: str = "hbvs run") -> int:
    """Print what a run on hardware did (its summary as JSON, or two lines); its exit status.

    A fault is one line on the error stream, ``COMMAND: error: ...`` as every other error.

    Raises
    ------
    RobotError
        The robot did not confirm the final stop (after the summary is printed and written):
        it may still be moving.
    """
    import json

    from hbvs.runtime.loop import StopReason

    fault = StopReason(summary.stop_reason).fault
    if as_json:
        print(json.dumps(summary.as_dict(), indent=2))
    else:
        said = "" if fault else f": {summary.message}"
        print(f"ended {summary.stop_reason} after {summary.end_time_s:.1f} s{said}")
        print(f"run folder: {run_dir}")
    if fault:  # what went wrong, on the error stream (the summary has it too)
        print(f"{command}: error: {summary.message}", file=sys.stderr)
    check_stopped(summary.robot_stop)
    return exit_status(summary)


def check_stopped(robot_stop: str | None) -> None:
    """Refuse to end quietly when the final stop was not confirmed (``robot_stop`` is
    ``not confirmed`` or ``failed: ...``): the robot may still be moving.

    Raises
    ------
    RobotError
        In one line, saying what to do.
    """
    from hbvs.core.errors import RobotError

    state = robot_stop or ""
    if state == "not confirmed" or state.startswith("failed"):
        raise RobotError(
            f"the robot did not confirm the stop ({state}): it may still be moving; stop it by "
            "hand (switch it off) and check its link"
        )


def recorders(args: argparse.Namespace) -> list[Any]:
    """The observers (:mod:`hbvs.runtime.step`) the recording options name: ``--bag``,
    ``--rerun``.
    """
    observers: list[Any] = []
    if getattr(args, "bag", None) is not None:
        from hbvs.record.bag import BagWriter

        observers.append(BagWriter(args.bag))
    if getattr(args, "rerun", None) is not None:
        from hbvs.record.rerun_log import RerunRecorder

        observers.append(RerunRecorder(args.rerun))
    return observers
