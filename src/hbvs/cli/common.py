"""What the run commands share after parsing: exit codes, the outputs' checks, the recorders."""

from __future__ import annotations

import argparse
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


def run_outputs(args: argparse.Namespace) -> dict[str, list[Any]]:
    """Check the outputs of ``run`` before any work: ``--record`` must be a new or empty folder
    outside the camera's folder, and neither it nor ``--out`` an input. Returns the inputs and
    folders being read, for :func:`~hbvs.record.runfolder.prepare_out_dir`.
    """
    from hbvs.record.outputs import output_folder

    spec = str(getattr(args, "camera", "") or "")
    camera = Path(spec) if spec.strip() and "\0" not in spec else None
    inputs = [args.target, args.calibration, args.config]
    folders = []
    if camera is not None and camera.is_dir():
        folders.append(camera)
    elif camera is not None and camera.is_file():
        inputs.append(camera)
    record = getattr(args, "record", None)
    if record is not None:
        output_folder(record, "--record", inputs=inputs, folders=folders)
    if args.out is not None:
        output_folder(args.out, "--out", reuse=args.overwrite, inputs=inputs, folders=folders)
    return {"inputs": inputs, "folders": folders}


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
