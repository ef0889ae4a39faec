"""Per-step run log: one CSV row per step, written and flushed as the run goes (an observer of
the loop's :class:`~hbvs.runtime.step.Step`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from hbvs.core.errors import InputError
from hbvs.core.lifetime import Closing
from hbvs.runtime.step import Step

#: Timed stages of a step: the loop's own (sense, control) and the front end's.
STAGES = ("sense", "capture", "features", "matching", "tracking", "fit", "epipoles", "control")
#: Columns every log has, in order; controller telemetry columns follow them.
CORE_FIELDS: tuple[str, ...] = (
    "step",
    "t_s",
    "x_m",
    "z_m",
    "phi_deg",
    "valid",
    *(f"H_{r}{c}" for r in (1, 2, 3) for c in (1, 2, 3)),
    "h13",
    "h33",
    "e_cx",
    "e_tx",
    "psi_deg",
    "x_over_d",
    "z_over_d",
    "phi_hat_deg",
    "matches",
    "inliers",
    "rms_px",
    "latency_ms",
    "v_cmd",
    "w_cmd",
    "v",
    "w",
    "status",
    "message",
    *(f"ms_{stage}" for stage in STAGES),
)


def _fmt(value: object) -> str:
    """One cell: floats to 10 significant digits (NaN empty), booleans as 0/1."""
    kind = type(value)  # the common exact types first: a row has about fifty cells
    if kind is float:
        return "" if value != value else format(value, ".10g")
    if kind is str:
        return value
    if kind is int:
        return str(value)
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.10g}"
    return str(value)


class RunLog(Closing):
    """A CSV log whose rows reach the disk as they are written (a crash keeps every step done).

    Parameters
    ----------
    path : pathlib.Path
        The CSV file to create.
    extra_fields : sequence of str
        Controller telemetry columns, after :data:`CORE_FIELDS`.
    """

    def __init__(self, path: Path, extra_fields: Sequence[str] = ()) -> None:
        self.path = Path(path)
        self.fields = (*CORE_FIELDS, *extra_fields)
        self._file: IO[str] = self.path.open("w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file)
        self._writer.writerow(self.fields)
        self._file.flush()
        self.rows = 0

    def start(self, run: object) -> None:
        """Nothing to do: the file and its header were written when the log was opened."""

    def step(self, step: Step) -> None:
        """Write the row of one step and flush it."""
        m, command = step.measurement, step.command
        row: dict[str, object] = {"step": step.k, "t_s": step.t, "valid": m.valid}
        if (truth := step.truth) is not None:
            row.update(x_m=truth.x, z_m=truth.z, phi_deg=math.degrees(truth.phi))
        if m.H is not None:
            row.update({f"H_{r + 1}{c + 1}": float(m.H[r, c]) for r in range(3) for c in range(3)})
            row.update(h13=m.h13, h33=m.h33)
        row.update(e_cx=m.e_cx, e_tx=m.e_tx, psi_deg=math.degrees(m.psi))
        if m.pose_scaled is not None:
            ps = m.pose_scaled
            row.update(x_over_d=ps.x_over_d, z_over_d=ps.z_over_d, phi_hat_deg=math.degrees(ps.phi))
        if m.matches >= 0:
            row.update(matches=m.matches, inliers=m.inliers, rms_px=m.rms_px)
        row["latency_ms"] = 1000.0 * m.latency_s
        (v_cmd, w_cmd), (v, w) = step.sent, step.applied
        row.update(v_cmd=v_cmd, w_cmd=w_cmd, v=v, w=w)
        row.update(status=command.status.value, message=command.message or m.reason)
        row.update(command.telemetry)
        for stage, seconds in step.timings.items():
            if stage in STAGES:
                row[f"ms_{stage}"] = 1000.0 * seconds
        self._writer.writerow([_fmt(row.get(name, "")) for name in self.fields])
        self._file.flush()
        self.rows += 1

    def close(self) -> None:
        """Close the file (rows already written are on disk either way)."""
        if not self._file.closed:
            self._file.close()


#: Columns that hold numbers (or nothing) in every log; a row where one does not is damaged.
NUMERIC_FIELDS = tuple(name for name in CORE_FIELDS if name not in ("status", "message"))


@dataclass(frozen=True)
class LogRows:
    """A run log read back: its valid rows, and the damaged ones left out.

    Attributes
    ----------
    columns : dict[str, list[str]]
        The valid rows, as columns of strings (empty string = no value).
    skipped : list[tuple[int, str]]
        ``(line, why)`` of each row left out (1-based line numbers of the file).
    """

    columns: dict[str, list[str]]
    skipped: list[tuple[int, str]] = field(default_factory=list)


def _damage(row: list[str], header: Sequence[str], numeric: Sequence[int]) -> str:
    """Why a row is damaged, or ``""``."""
    if len(row) != len(header):
        return f"{len(row)} of {len(header)} fields"
    if any("\ufffd" in cell for cell in row):
        return "bytes that are not text"
    for i in numeric:
        cell = row[i]
        if cell == "":
            continue
        try:
            float(cell)
        except ValueError:
            return f"{header[i]} is {cell[:20]!r}, not a number"
    step = row[0]
    if not step.isdigit():
        return f"step is {step[:20]!r}"
    return ""


def _text_lines(path: Path) -> Iterator[str]:
    """The file's lines as text, streamed: bytes that are not UTF-8 and NULs replaced."""
    with path.open("r", encoding="utf-8", errors="replace", newline="") as f:
        for line in f:
            yield line.replace("\0", "\ufffd")


def _count_lines(path: Path) -> tuple[int, bool]:
    """Lines in the file, and whether it ends with a line break (read in blocks)."""
    lines, last = 0, b""
    with path.open("rb") as f:
        while block := f.read(1 << 20):
            lines += block.count(b"\n")
            last = block[-1:]
    return lines, last == b"\n"


def load_log(path: Path, max_rows: int | None = None) -> LogRows:
    """Read a run log, leaving out damaged rows (a row cut short by a crash or ``kill -9``,
    bytes that are not text, a number that is not one) and saying which.

    The file is streamed, so memory stays bounded by what is kept: with ``max_rows``, every
    k-th valid row (k the smallest stride that keeps at most about ``max_rows``) and the last
    one, as a figure needs; damaged rows are found in all of them.

    Raises
    ------
    InputError
        The file is missing, unreadable, or has no header of a run log.
    """
    path = Path(path)
    try:
        lines, ends_whole = _count_lines(path)
        reader = csv.reader(_text_lines(path))
        header = next(reader, [])
    except OSError as exc:
        raise InputError(f"cannot read the log {path}: {exc.strerror or exc}") from None
    except csv.Error:
        header = []
    if not header or header[0] != "step":
        raise InputError(f"{path} does not start with a run log's header (step, t_s, ...)")
    stride = 1 if not max_rows else max(1, math.ceil(lines / max_rows))
    numeric = [i for i, name in enumerate(header) if name in NUMERIC_FIELDS]
    columns: dict[str, list[str]] = {name: [] for name in header}
    skipped: list[tuple[int, str]] = []
    good = 0
    held: tuple[int, list[str]] | None = None  # the last valid row, kept whatever the stride

    def keep(row: list[str]) -> None:
        for name, cell in zip(header, row, strict=True):
            columns[name].append(cell)

    def judge(number: int, row: list[str], last: bool) -> None:
        nonlocal good, held
        why = _damage(row, header, numeric)
        if not why and last and not ends_whole:
            why = "cut short (no end of line)"
        if why:
            skipped.append((number, why))
            return
        if good % stride == 0:
            keep(row)
            held = None
        else:
            held = (number, row)
        good += 1

    pending: tuple[int, list[str]] | None = None
    try:
        for row in reader:
            if not row:
                continue
            if pending is not None:
                judge(*pending, last=False)
            pending = (reader.line_num, row)
    except csv.Error as exc:  # an unterminated quote: the rest of the file is one cut row
        if pending is not None:
            judge(*pending, last=False)
            pending = None
        skipped.append((reader.line_num, f"unreadable ({exc})"))
    except OSError as exc:
        raise InputError(f"cannot read the log {path}: {exc.strerror or exc}") from None
    if pending is not None:
        judge(*pending, last=True)
    if held is not None:  # the run's last step, for the end of the path
        keep(held[1])
    return LogRows(columns, skipped)


def read_log(path: Path) -> dict[str, list[str]]:
    """Read a run log back as columns of strings (empty string = no value); damaged rows are
    left out (:func:`load_log` says which).
    """
    return load_log(path).columns
