"""Run folders: where every run writes its configuration, log, figures and summary.

A run folder holds ``config.toml`` (the resolved configuration), ``log.csv`` (one row a step,
flushed as the run goes), ``summary.json`` and the figures.

A run owns its folder alone. :func:`claim_run_dir` creates it atomically (``mkdir``, which
fails when the folder exists) or accepts an existing empty one, and takes an exclusive lock
(``fcntl.flock`` on ``.hbvs-lock`` inside it) that is held for the run's lifetime, so two runs
can never share a folder: the second is refused with one line. A folder that holds files is
refused unless ``overwrite``: then it is reused, under the lock, and the run's own files there
(:data:`RUN_FILES`, :data:`RUN_PATTERNS`) are removed first and written anew; other files are
left alone. When a command fails before its first step, the claim removes what it made, so a
failure leaves no half-made run folder.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Sequence
from datetime import datetime
from pathlib import Path
from types import TracebackType

from hbvs.core.errors import ConfigError
from hbvs.record.outputs import PRIVATE_PREFIX, folder_entries, output_folder
from hbvs.record.runlog import RunLog
from hbvs.record.summary import RunSummary

try:  # POSIX; elsewhere folders are created exclusively but not locked
    import fcntl
except ImportError:  # pragma: no cover - not on Linux
    fcntl = None  # type: ignore[assignment]

#: The lock file a run holds in its folder for as long as it runs.
LOCK_NAME = f"{PRIVATE_PREFIX}lock"
#: The files a homing run writes in its folder (``simulate``, ``run``, ``replay``).
_HOMING = (
    "config.toml",
    "log.csv",
    "summary.json",
    "outputs.png",
    "commands.png",
    "epipoles.png",
    "path.png",
)
#: What each command writes in its folder (names, then patterns): ``--overwrite`` replaces
#: these and nothing else, so a command never deletes another's files.
OWN_FILES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "simulate": (_HOMING, ()),
    "run": (_HOMING, ()),
    "replay": (_HOMING, ()),
    "sweep": (("runs.csv", "summary.json"), ("map_*.png",)),
    "routes": (("runs.csv", "summary.json"), ("route_*.png",)),
    "teach": (
        ("config.toml", "log.csv", "summary.json", "route.json", "camera.yaml", "route.png"),
        ("keys/key_*.png",),
    ),
    "repeat": (("config.toml", "log.csv", "summary.json", "route.png"), ()),
}
#: Every command's files (a command not listed replaces any of them).
RUN_FILES = tuple(dict.fromkeys(n for names, _ in OWN_FILES.values() for n in names))
RUN_PATTERNS = tuple(dict.fromkeys(q for _, pats in OWN_FILES.values() for q in pats))
#: A folder holding this is a route: only ``teach`` may write over it.
ROUTE_MARK = "route.json"


def new_run_dir(command: str, root: Path = Path("runs")) -> Path:
    """A fresh ``runs/COMMAND-DATE-TIME`` path (with a suffix if that one exists)."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path(root) / f"{command}-{stamp}"
    candidate, n = base, 1
    while candidate.exists():
        n += 1
        candidate = base.with_name(f"{base.name}-{n}")
    return candidate


def _holder(lock: Path) -> str:
    try:
        pid = lock.read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError):
        return ""
    return f" (process {pid})" if pid.isdigit() else ""


def _lock(folder: Path) -> int | None:
    """Take the folder's lock; ``None`` where locks are not available."""
    if fcntl is None:
        return None
    path = folder / LOCK_NAME
    for _ in range(5):
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise ConfigError(
                f"output folder {folder} is in use by another run{_holder(path)}: choose "
                "another --out or wait for that run to end"
            ) from None
        try:  # the holder before us may have removed the file as we opened it: try again
            current = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            current = False
        if current:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode("ascii"))
            return fd
        os.close(fd)
    raise ConfigError(f"cannot lock the output folder {folder}: it keeps changing")


def _run_files(folder: Path, command: str) -> list[Path]:
    """The files of ``folder`` that ``command`` writes (and so replaces)."""
    names, patterns = OWN_FILES.get(command, (RUN_FILES, RUN_PATTERNS))
    found = [folder / name for name in names if (folder / name).is_file()]
    for pattern in patterns:
        found += sorted(p for p in folder.glob(pattern) if p.is_file())
    return found


def _has_steps(log: Path) -> bool:
    try:
        with log.open("rb") as f:
            f.readline()  # the header
            return bool(f.readline())
    except OSError:
        return False


class RunDir:
    """A claimed run folder: its path, and the lock held until :meth:`release`.

    Use it as a context manager: leaving it releases the lock, and leaving it by an exception
    before the run logged a step removes what the claim and the run made (:meth:`discard`).
    """

    def __init__(self, path: Path, created: list[Path], fd: int | None, command: str = "") -> None:
        self.path = path
        self._created = created  # folders made by the claim, innermost first
        self._fd = fd
        self.command = command

    def release(self) -> None:
        """Give the folder up: remove the lock file and unlock it."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        lock = self.path / LOCK_NAME
        try:
            if os.stat(lock).st_ino == os.fstat(fd).st_ino:
                lock.unlink()
        except OSError:
            pass
        os.close(fd)

    def discard(self, force: bool = False) -> None:
        """Remove the run's files and the folders the claim made, unless the run got as far
        as a logged step, a sweep's row or a summary (those are kept, whatever happened next;
        ``force`` removes them too).
        """
        done = (self.path / "summary.json").exists() or any(
            _has_steps(self.path / name) for name in ("log.csv", "runs.csv")
        )
        if done and not force:
            return
        for p in _run_files(self.path, self.command):
            p.unlink(missing_ok=True)
        for folder in self._created:
            try:
                left = [p for p in folder.iterdir() if p.name != LOCK_NAME]
            except OSError:
                return
            if left:
                return
            if folder == self.path:
                self.release()
            (folder / LOCK_NAME).unlink(missing_ok=True)
            try:
                folder.rmdir()
            except OSError:
                return

    def __enter__(self) -> RunDir:
        return self

    def __exit__(
        self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        if t is not None:
            self.discard()
        self.release()


def _make(path: Path) -> list[Path]:
    """Create ``path`` and missing parents; the folders made, innermost first.

    The list leaves ``path`` out when it was there already (made by another process, perhaps).
    """
    missing = []
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        missing.append(parent)
        parent = parent.parent
    made = []
    try:
        for folder in reversed(missing):
            try:
                os.mkdir(folder)
                made.insert(0, folder)
            except FileExistsError:
                pass
        os.mkdir(path)
    except FileExistsError:
        if not path.is_dir():
            raise ConfigError(f"output path {path} exists and is not a folder") from None
        return made
    except OSError as exc:
        raise ConfigError(f"cannot create the output folder {path}: {exc.strerror}") from None
    return [path, *made]


def claim_run_dir(
    out: Path | None,
    command: str,
    overwrite: bool,
    *,
    inputs: Iterable[Path | str | None] = (),
    folders: Iterable[Path | str | None] = (),
    root: Path = Path("runs"),
) -> RunDir:
    """Create (or, with ``overwrite``, reuse) a run folder and lock it for this run alone.

    Parameters
    ----------
    out : pathlib.Path or None
        The folder; ``None`` makes a fresh ``ROOT/COMMAND-DATE-TIME``.
    command : str
        The command's name, for the default folder.
    overwrite : bool
        Reuse a folder that holds files: the files ``command`` writes (:data:`OWN_FILES`) are
        removed first, nothing else; a folder holding a route is refused unless teaching.
    inputs, folders : iterable of path
        Files and folders the command reads: the run folder may not be or lie inside one of
        the folders, nor, when reused, hold one of the inputs.
    root : pathlib.Path
        Where default folders go.

    Raises
    ------
    ConfigError
        The path is a file, the folder is not empty (without ``overwrite``), another run holds
        it, it is or would overwrite an input, or it cannot be created.
    """
    inputs, folders = list(inputs), list(folders)
    if out is None:
        for _ in range(1000):
            path = new_run_dir(command, root)
            output_folder(path, "--out", inputs=inputs, folders=folders)
            created = _make(path)
            if created and created[0] == path:
                break  # made by us, not by a run started in the same second
        else:
            raise ConfigError(f"cannot find a free run folder name in {root}")
    else:
        path = output_folder(out, "--out", reuse=overwrite, inputs=inputs, folders=folders)
        created = _make(path)
    run = RunDir(path, created, None, command)
    try:
        run._fd = _lock(path)
        if folder_entries(path) and not overwrite:
            raise ConfigError(
                f"output folder {path} is not empty: choose another --out or add --overwrite "
                f"(which replaces the {command} run's own files there)"
            )
        names, _ = OWN_FILES.get(command, (RUN_FILES, RUN_PATTERNS))
        for name in names:
            if (path / name).exists() and not (path / name).is_file():
                raise ConfigError(
                    f"output folder {path} holds {name}, which is not a file, where the run "
                    "writes its own: move it away or choose another --out"
                )
        if command != "teach" and (path / ROUTE_MARK).is_file():
            raise ConfigError(
                f"output folder {path} holds a route ({ROUTE_MARK}): give the {command} run "
                "a folder of its own"
            )
    except ConfigError:
        run.release()
        raise
    for p in _run_files(path, command):
        p.unlink()
    return run


def open_run_folder(out_dir: Path, config_toml: str, extra_fields: Sequence[str]) -> RunLog:
    """Start a run folder: the resolved ``config.toml`` and the log, opened for writing."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "config.toml").write_text(config_toml, encoding="utf-8")
    return RunLog(out_dir / "log.csv", extra_fields)


def close_run_folder(out_dir: Path, summary: RunSummary, figures: bool) -> RunSummary:
    """Finish a run folder: the figures (if asked and there are steps) and ``summary.json``;
    returns the summary, naming the figures written.
    """
    out_dir = Path(out_dir)
    if figures and summary.iterations:
        from hbvs.record.figures import make_figures

        summary = summary.with_figures([p.name for p in make_figures(out_dir)])
    text = json.dumps(summary.as_dict(), indent=2) + "\n"
    (out_dir / "summary.json").write_text(text, encoding="utf-8")
    return summary
