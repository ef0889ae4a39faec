"""Recorded frames: a folder of images with ``timestamps.csv`` (columns ``file,t_s``), as
``hbvs run --record`` and ``hbvs simulate --record`` write it and ``hbvs replay`` reads it.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from hbvs.core.errors import InputError, SourceEnded
from hbvs.core.lifetime import Closing

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")
#: Most frames a recording's ``timestamps.csv`` may list.
MAX_FRAMES = 1_000_000
#: Largest ``timestamps.csv`` read, bytes (about 40 bytes a frame).
MAX_TIMESTAMPS_BYTES = 64 * 1024 * 1024
#: The file that lists a recording's frames and their times.
TIMESTAMPS = "timestamps.csv"


def _frame_path(folder: Path, name: str, stamps: Path, line: int) -> Path:
    """A frame listed in ``timestamps.csv``: a file name inside the recording's folder."""
    if not name or Path(name).is_absolute() or ".." in Path(name).parts or "\0" in name:
        raise InputError(f"{stamps} line {line}: {name!r:.60} is not a file name inside {folder}")
    return folder / name


def _read_timestamps(folder: Path, stamps: Path) -> list[tuple[float, Path]]:
    if stamps.stat().st_size > MAX_TIMESTAMPS_BYTES:
        raise InputError(f"{stamps} is larger than {MAX_TIMESTAMPS_BYTES >> 20} MB")
    try:
        with stamps.open(newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames is None or not {"file", "t_s"} <= set(reader.fieldnames):
                raise InputError(f"{stamps} needs the columns file,t_s")
            frames = []
            for row in reader:
                if len(frames) >= MAX_FRAMES:
                    raise InputError(f"{stamps} lists more than {MAX_FRAMES:,} frames")
                line = reader.line_num
                try:
                    t = float(row["t_s"] or "")
                except (TypeError, ValueError):
                    raise InputError(f"{stamps} line {line}: t_s is not a number") from None
                if not math.isfinite(t):
                    raise InputError(f"{stamps} line {line}: t_s is {row['t_s']}, not finite")
                frames.append((t, _frame_path(folder, row["file"] or "", stamps, line)))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{stamps} is not a readable CSV file ({exc})") from None
    return frames


class BadFrame(InputError):
    """A recorded frame is missing or cannot be decoded (a fault of the recording)."""


#: What a bad frame's message advises where the command has ``--skip-bad-frames``.
SKIP_BAD_REMEDY = "fix the recording or add --skip-bad-frames to leave such frames out"
#: What it advises where it has not (a folder as a live ``--camera``).
FIX_REMEDY = "fix the recording, or move that frame out of the folder"


class FolderSource(Closing):
    """Frames recorded in a folder, in name order, with times from ``timestamps.csv``
    (columns ``file,t_s``, file names inside the folder) when present, else ``index / rate_hz``.

    After the last frame :meth:`read` raises :class:`~hbvs.core.errors.SourceEnded` (the run
    ends with ``end of frames``). A listed frame that is missing, empty or cannot be decoded is
    a bad frame: with ``skip_bad`` it is left out, and its name added to :attr:`skipped`;
    without (the default) :meth:`read` raises :class:`BadFrame` naming it, and ``remedy``
    (what to do; the command's ``--skip-bad-frames`` by default). Frames that are missing are
    found when the folder is opened, before any work starts.

    Raises
    ------
    InputError
        No such folder, a malformed ``timestamps.csv``, no frames, or (without ``skip_bad``) a
        listed frame that is not a file.
    """

    def __init__(
        self,
        folder: Path,
        rate_hz: float = 10.0,
        skip_bad: bool = False,
        remedy: str = SKIP_BAD_REMEDY,
    ) -> None:
        self.folder = Path(folder)
        self.skip_bad = skip_bad
        self.remedy = remedy
        self.skipped: list[str] = []
        self.error: str | None = None  # why the recording ended early, without skip_bad
        if not self.folder.is_dir():
            raise InputError(f"frame folder not found: {self.folder}")
        stamps = self.folder / "timestamps.csv"
        if stamps.is_file():
            self.frames = _read_timestamps(self.folder, stamps)
        else:
            files = sorted(p for p in self.folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
            self.frames = [(k / rate_hz, p) for k, p in enumerate(files)]
        if not self.frames:
            raise InputError(f"no images in {self.folder}")
        for _, path in self.frames:
            if not path.is_file() or path.stat().st_size == 0:
                self._bad(path, "missing" if not path.exists() else "not a file or empty")
        self._next = 0

    def _bad(self, path: Path, why: str) -> None:
        if not self.skip_bad:
            self.error = f"recorded frame {path.name} is {why}: {self.remedy}"
            raise BadFrame(self.error)
        if path.name not in self.skipped:
            self.skipped.append(path.name)

    def __len__(self) -> int:
        return len(self.frames)

    def read(self) -> tuple[float, np.ndarray]:
        """The next good recorded frame; :class:`SourceEnded` after the last one."""
        from hbvs.core.imageio import read_image

        while self._next < len(self.frames):
            t, path = self.frames[self._next]
            self._next += 1
            if path.name in self.skipped:
                continue
            try:
                return t, read_image(path)
            except InputError as exc:
                self._bad(path, f"unreadable ({exc})")
        raise SourceEnded(f"end of the recorded frames ({len(self.frames)} in {self.folder})")

    def close(self) -> None:
        """Nothing to release."""
