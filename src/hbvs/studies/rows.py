"""A sweep's row: one run's task, the columns of ``runs.csv``, a row from a run's summary.

A leaf: it imports no other studies module, so that planning (:mod:`hbvs.studies.sweep`),
running (:mod:`hbvs.studies.sweep_run`) and reporting (:mod:`hbvs.studies.sweep_report`) all
build on it without importing each other in a circle.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from hbvs.record.summary import RunSummary
from hbvs.runtime.loop import StopReason


@dataclass(frozen=True)
class Task:
    """One run of a sweep."""

    variant: str
    config: dict[str, Any]
    x_m: float
    z_m: float
    phi_deg: float
    seed: int
    needs_view: bool = True
    """Success also needs the target's centre in view at every step (no search)."""


ROW_FIELDS = (
    "controller",
    "x_m",
    "z_m",
    "phi_deg",
    "seed",
    "success",
    "reached_target",
    "converged",
    "stop_reason",
    "final_position_m",
    "final_heading_deg",
    "time_s",
    "limit_s",
    "time_ratio",
    "path_m",
    "turn_rad",
    "target_in_view",
    "steps_out_of_view",
    "target_lost",
    "reversals",
    "corrections",
    "searches",
    "search_time_s",
    "case",
    "wall_time_s",
    "message",
)

#: The stop reason of a run that could not begin (a start its controller cannot see from).
CANNOT_START = "cannot start"
#: The stop reason of a run that raised an error of its own.
RUN_ERROR = "error"


def _task_cells(task: Task) -> dict[str, Any]:
    """The cells a row takes from its task: the controller and the start."""
    return {
        "controller": task.variant,
        "x_m": task.x_m,
        "z_m": task.z_m,
        "phi_deg": task.phi_deg,
        "seed": task.seed,
    }


def task_row(task: Task, s: RunSummary) -> dict[str, Any]:
    """The CSV row of a task's run, from the run's summary ``s`` (a simulation's: with truth)."""
    truth = s.sim
    if truth is None:
        raise ValueError("a sweep row needs a simulated run's summary (with its truth)")
    in_view = bool(truth.target_in_view) or not task.needs_view
    success = bool(truth.reached_target and in_view and s.converged)
    return {
        **_task_cells(task),
        "success": success,
        "reached_target": truth.reached_target,
        "converged": s.converged,
        "stop_reason": s.stop_reason.value,
        "final_position_m": truth.position_error_m,
        "final_heading_deg": truth.heading_error_deg,
        "time_s": s.end_time_s,
        "limit_s": truth.limit_s,
        "time_ratio": _ratio(s.end_time_s, truth.limit_s),
        "path_m": truth.path_m,
        "turn_rad": truth.turn_rad,
        "target_in_view": truth.target_in_view,
        "steps_out_of_view": truth.steps_out_of_view,
        "target_lost": s.stop_reason is StopReason.TARGET_LOST or not in_view,
        "reversals": s.reversals,
        "corrections": s.state.get("corrections"),
        "searches": s.state.get("searches", 0),
        "search_time_s": s.state.get("search_time_s", 0.0),
        "case": s.case,
        "wall_time_s": s.wall_time_s,
        "message": s.message,
    }


def _ratio(time_s: float, limit_s: float | None) -> float | None:
    """A run's time over the wheel limit's (``None`` where there is no limit, or it is zero:
    a start at the target).
    """
    if limit_s is None or limit_s <= 0.0:
        return None
    return time_s / limit_s


def failed_row(task: Task, reason: str, message: str) -> dict[str, Any]:
    """The row of a run that never ran (``reason``: :data:`CANNOT_START` or :data:`RUN_ERROR`):
    a failure where it started, the robot never having moved, with the error's one line.
    """
    return {
        **_task_cells(task),
        "success": False,
        "reached_target": False,
        "converged": False,
        "stop_reason": reason,
        "final_position_m": math.hypot(task.x_m, task.z_m),
        "final_heading_deg": abs(task.phi_deg),
        "time_s": 0.0,
        "limit_s": None,
        "time_ratio": None,
        "path_m": 0.0,
        "turn_rad": 0.0,
        "target_in_view": None,
        "steps_out_of_view": None,
        "target_lost": False,
        "reversals": 0,
        "corrections": None,
        "searches": 0,
        "search_time_s": 0.0,
        "case": None,
        "wall_time_s": 0.0,
        "message": message,
    }


def _writer(f: IO[str]) -> csv.DictWriter[str]:
    w = csv.DictWriter(f, fieldnames=ROW_FIELDS)
    w.writeheader()
    return w


def _cells(row: dict[str, Any]) -> dict[str, Any]:
    return {k: row.get(k) for k in ROW_FIELDS}


def write_rows(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    """The per-run CSV."""
    with Path(path).open("w", newline="", encoding="utf-8") as f:
        w = _writer(f)
        for r in rows:
            w.writerow(_cells(r))


class RowSink:
    """``runs.csv`` written a row at a time, flushed, as the runs finish."""

    def __init__(self, path: Path) -> None:
        self._file = Path(path).open("w", newline="", encoding="utf-8")
        self._writer = _writer(self._file)
        self._file.flush()

    def write(self, row: dict[str, Any]) -> None:
        """Append one row, and flush it."""
        self._writer.writerow(_cells(row))
        self._file.flush()

    def __enter__(self) -> RowSink:
        return self

    def __exit__(self, *exc: object) -> None:
        self._file.close()
