"""What the run commands share after parsing: exit codes and the recorders."""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from typing import Any

#: Exit status of a run that ended without reaching the target.
EXIT_NOT_REACHED = 3


def exit_status(summary: Mapping[str, Any]) -> int:
    """A real or replayed run's exit status: 0 converged, 1 a fault, 3 ended without the target."""
    from hbvs.runtime.loop import StopReason

    if summary["converged"]:
        return 0
    return 1 if StopReason(summary["stop_reason"]).fault else EXIT_NOT_REACHED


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
