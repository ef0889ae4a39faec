"""Output paths, checked before any work starts, so that no input is ever overwritten.

Every command names its inputs (files it reads, folders it reads) and asks these functions
about each path it will write. A path is refused, with one :class:`~hbvs.core.errors.ConfigError`
line, when it is empty; when it resolves to one of the inputs (symbolic and hard links
included) or lies inside a folder being read; when a file is expected and a folder is there (or
the reverse); when its extension is not one the writer can make; or when its folder does not
exist or cannot be written. Nothing is created here: the checks run before the command does
anything, so a refused path leaves nothing behind.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path

import cv2

from hbvs.core.errors import ConfigError

#: Image extensions every drawing and target can be written as (8-bit grey or BGR).
IMAGE_OUT_SUFFIXES: tuple[str, ...] = tuple(
    s
    for s in (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")
    if cv2.haveImageWriter(f"x{s}")
)
#: Video extensions ``--video`` writes (H.264 in MP4).
VIDEO_OUT_SUFFIXES = (".mp4",)
#: Calibration file extensions, by format.
CALIBRATION_OUT_SUFFIXES = {"opencv": (".yaml", ".yml", ".json"), "ros": (".yaml", ".yml")}


#: Names starting so are hbvs's own bookkeeping (a run folder's lock, a writability probe).
PRIVATE_PREFIX = ".hbvs-"


def folder_entries(folder: Path) -> list[Path]:
    """What a folder holds, leaving out hbvs's own bookkeeping files."""
    return [p for p in Path(folder).iterdir() if not p.name.startswith(PRIVATE_PREFIX)]


def _text(path: Path | str | None) -> str:
    return "" if path is None else os.fspath(path)


def _resolved(path: Path) -> Path:
    return Path(os.path.abspath(path)).resolve()


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_not_input(
    path: Path,
    what: str,
    inputs: Iterable[Path | str | None] = (),
    folders: Iterable[Path | str | None] = (),
) -> None:
    """Refuse an output path that is one of the inputs or lies inside a folder being read.

    Parameters
    ----------
    path : pathlib.Path
        The output (file or folder).
    what : str
        How the user named it (``"--draw"``), for the message.
    inputs : iterable of path
        Files the command reads (``None`` entries are ignored).
    folders : iterable of path
        Folders the command reads; nothing may be written inside them.

    Raises
    ------
    ConfigError
        The path is an input, or inside a folder being read.
    """
    out = _resolved(path)
    for given in inputs:
        if not _text(given):
            continue
        src = Path(given)
        if out == _resolved(src) or _same_file(out, src):
            raise ConfigError(
                f"{what} {path} is an input of this command ({given}): writing it would "
                "destroy it; choose another path"
            )
    for given in folders:
        if not _text(given):
            continue
        folder = _resolved(Path(given))
        if out == folder or folder in out.parents:
            raise ConfigError(
                f"{what} {path} lies inside the folder {given} this command reads: "
                "choose a path outside it"
            )


def writable_folder(folder: Path) -> bool:
    """Whether a file can be created in ``folder`` (tried: permissions alone do not tell, for
    the superuser, a read-only file system or a pseudo file system such as ``/proc``).
    """
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        return False
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".hbvs-probe-")
    except OSError:
        return False
    os.close(fd)
    os.unlink(name)
    return True


def _check_writable_folder(folder: Path, what: str, path: Path) -> None:
    if not folder.is_dir():
        kind = "is not a folder" if folder.exists() else "does not exist"
        raise ConfigError(f"{what} {path}: the folder {folder} {kind}; create it first")
    if not writable_folder(folder):
        raise ConfigError(f"{what} {path}: the folder {folder} is not writable")


def _nearest_existing(path: Path) -> Path:
    current = Path(os.path.abspath(path))
    while not current.exists() and current != current.parent:
        current = current.parent
    return current


#: The longest name of one path component most file systems allow, bytes.
NAME_MAX = 255


def check_path_text(path: Path | str | None, what: str) -> Path:
    """Refuse an output path whose name no writer can use; returns it as a path.

    Raises
    ------
    ConfigError
        Empty; a NUL character; a name that is not valid UTF-8 (OpenCV's and Rerun's writers
        crash on one); a component over :data:`NAME_MAX` bytes; a symbolic-link loop on the way.
    """
    text = _text(path)
    if not text.strip():
        raise ConfigError(f"{what} is an empty path: give a file or folder name")
    if "\0" in text:
        raise ConfigError(f"{what} {text!r} holds a NUL character")
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        shown = os.fsencode(text).decode("utf-8", "replace")
        raise ConfigError(
            f"{what} {shown!r}: the name is not valid UTF-8, which the writers need; rename it"
        ) from None
    for part in Path(text).parts:
        if len(os.fsencode(part)) > NAME_MAX:
            raise ConfigError(
                f"{what}: the name {part[:40]}... is {len(os.fsencode(part))} bytes long; file "
                f"systems allow {NAME_MAX}: give a shorter one"
            )
    try:
        _resolved(Path(text))
    except (RuntimeError, OSError) as exc:  # a symbolic-link loop, or a name too long
        raise ConfigError(f"{what} {text}: {_reason(exc)}: give another path") from None
    return Path(text)


def _reason(exc: BaseException) -> str:
    if isinstance(exc, RuntimeError) or getattr(exc, "errno", None) == errno.ELOOP:
        return "a symbolic-link loop is on the way"
    return getattr(exc, "strerror", None) or str(exc)


def output_file(
    path: Path | str | None,
    what: str,
    suffixes: Sequence[str],
    *,
    inputs: Iterable[Path | str | None] = (),
    folders: Iterable[Path | str | None] = (),
    created: Iterable[Path | str | None] = (),
    overwrite: bool | None = None,
) -> Path:
    """Check a file the command will write; returns it as a path.

    Parameters
    ----------
    path : path
        The file.
    what : str
        The option that named it (``"--out"``), for messages.
    suffixes : sequence of str
        Extensions accepted (lower case, with the dot).
    inputs, folders : iterable of path
        What the command reads (see :func:`check_not_input`).
    created : iterable of path
        Folders the command itself will create before writing (its run folder): the file's
        folder may be one of them instead of an existing one; the file may not be one of them.
    overwrite : bool, optional
        When given, an existing file is replaced only if true (the command's ``--overwrite``);
        ``None`` leaves that to the caller.

    Raises
    ------
    ConfigError
        Empty path, wrong extension, a folder or a device at the path, an unwritable or
        missing folder, an input, one of the ``created`` folders, or an existing file without
        ``overwrite``.
    """
    path = check_path_text(path, what)
    if path.is_dir():
        raise ConfigError(f"{what} {path} is a folder: give a file name ending {suffixes[0]}")
    if path.suffix.lower() not in suffixes:
        if not path.suffix:
            raise ConfigError(f"{what} {path}: give a file name ending {', '.join(suffixes)}")
        raise ConfigError(
            f"{what} {path}: {path.suffix} is not supported; use {', '.join(suffixes)}"
        )
    if path.exists():
        if not stat.S_ISREG(path.stat().st_mode):
            raise ConfigError(f"{what} {path} is not a regular file (a device or a pipe?)")
        if not os.access(path, os.W_OK):
            raise ConfigError(f"{what} {path} exists and is not writable")
    check_not_input(path, what, inputs, folders)
    if overwrite is False and path.exists():
        raise ConfigError(
            f"{what} {path} exists: choose another file, or add --overwrite to replace it"
        )
    parent = _resolved(path).parent
    made = {_resolved(Path(c)) for c in created if _text(c)}
    if _resolved(path) in made:
        raise ConfigError(f"{what} {path} is also the run folder (--out): choose another path")
    if not any(parent == m or m in parent.parents for m in made):
        _check_writable_folder(parent, what, path)
    else:
        _check_writable_folder(_nearest_existing(parent), what, path)
    return path


def output_folder(
    path: Path | str | None,
    what: str,
    *,
    reuse: bool = False,
    inputs: Iterable[Path | str | None] = (),
    folders: Iterable[Path | str | None] = (),
) -> Path:
    """Check a folder the command will create (or reuse) and write into; returns it.

    Parameters
    ----------
    path : path
        The folder.
    what : str
        The option that named it, for messages.
    reuse : bool
        Accept a folder that holds files already (``--overwrite``); no input may lie inside it.
    inputs, folders : iterable of path
        What the command reads (see :func:`check_not_input`).

    Raises
    ------
    ConfigError
        Empty path, a file at the path, a non-empty folder without ``reuse``, an input inside
        it, an unwritable place, or a folder being read.
    """
    path = check_path_text(path, what)
    inputs, folders = list(inputs), list(folders)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{what} {path} exists and is not a folder")
    check_not_input(path, what, inputs, folders)
    if path.is_dir():
        if folder_entries(path):
            if not reuse:
                hint = (
                    " or add --overwrite (which replaces the run's own files there)"
                    if what == "--out"
                    else " (a new or empty one)"
                )
                raise ConfigError(f"{what} {path} is not empty: choose another folder{hint}")
            inside = _resolved(path)
            for given in inputs:
                src = _resolved(Path(given)) if _text(given) else None
                if src is not None and inside in src.parents:
                    raise ConfigError(
                        f"{what} {path} holds the input {given}: --overwrite would reuse "
                        "it; choose another folder"
                    )
        if not writable_folder(path):
            raise ConfigError(f"{what} {path} is not writable")
        return path
    base = _nearest_existing(path)
    if base.exists() and not base.is_dir():
        raise ConfigError(f"{what} {path}: cannot create it, {base} is a file")
    if not writable_folder(base):
        raise ConfigError(f"{what} {path}: cannot create it inside {base} (not a writable folder)")
    return path


def replace_link(path: str | os.PathLike[str]) -> Path:
    """``path``, about to be written: a symbolic link there is removed first.

    A writer opening a link writes into what it points to, which may be a file the user owns
    outside the run; with the link gone the output is a new file in its place, and the link's
    target is left as it was (as ``--overwrite`` treats a run folder's links).
    """
    out = Path(path)
    if out.is_symlink():
        out.unlink()
    return out
