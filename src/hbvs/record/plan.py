"""One output plan of a run command, checked once before any work.

``hbvs simulate``, ``hbvs run`` and ``hbvs replay`` write a run folder (``--out``) and, when
asked, a video (``--video``), a folder of frames (``--record``), a ROS 2 bag (``--bag``) and a
Rerun recording (``--rerun``). :class:`OutputPlan` names all of them with what the command
reads; :meth:`OutputPlan.check` refuses, with one :class:`~hbvs.core.errors.ConfigError` line
and before anything is created, every path that is unusable on its own
(:mod:`hbvs.record.outputs`), every writer whose optional dependency is missing, and every
pair of outputs that would collide: two outputs at one path, or any output inside the frames
folder or the bag (each is its writer's alone; ``hbvs replay`` reads them back whole). Files
may go inside the run folder itself (``--out D --video D/run.mp4``), not into a subfolder of it
that nothing would create.
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hbvs.core.errors import ConfigError
from hbvs.record.outputs import (
    VIDEO_OUT_SUFFIXES,
    check_path_text,
    output_file,
    output_folder,
)

#: The outputs a plan can hold: option, attribute, kind (``"file"`` or ``"folder"``).
OUTPUTS: tuple[tuple[str, str, str], ...] = (
    ("--out", "out", "folder"),
    ("--record", "record", "folder"),
    ("--bag", "bag", "folder"),
    ("--video", "video", "file"),
    ("--rerun", "rerun", "file"),
)
#: Folders nothing else may be written into: their writer owns them whole.
SEALED = ("--record", "--bag")


def _absolute(path: Path) -> Path:
    return Path(os.path.abspath(path)).resolve()


def _paths(given: Iterable[Path | str | None]) -> tuple[Path, ...]:
    return tuple(Path(p) for p in given if p is not None and os.fspath(p).strip())


@dataclass(frozen=True)
class OutputPlan:
    """Everything a run command will write, beside what it reads.

    Parameters
    ----------
    out : pathlib.Path or None
        The run folder; ``None`` for a fresh ``runs/COMMAND-DATE-TIME``
        (:func:`~hbvs.record.runfolder.claim_run_dir` makes it).
    overwrite : bool
        The command's ``--overwrite``: reuse a run folder that holds files, replace an
        existing video or Rerun file. Frames folders and bags are never replaced.
    inputs : tuple of pathlib.Path
        Files the command reads (configuration, target, calibration, textures).
    folders : tuple of pathlib.Path
        Folders the command reads (a frame folder, a bag); nothing is written inside them.
    record, bag : pathlib.Path or None
        ``--record`` and ``--bag``: new or empty folders.
    video, rerun : pathlib.Path or None
        ``--video`` (``.mp4``) and ``--rerun`` (``.rrd``) files.
    """

    out: Path | None = None
    overwrite: bool = False
    inputs: tuple[Path, ...] = ()
    folders: tuple[Path, ...] = ()
    record: Path | None = None
    bag: Path | None = None
    video: Path | None = None
    rerun: Path | None = None

    @classmethod
    def of(
        cls,
        args: Any,
        inputs: Iterable[Path | str | None] = (),
        folders: Iterable[Path | str | None] = (),
    ) -> OutputPlan:
        """The plan of a parsed command line: its ``--out``, ``--overwrite``, ``--record``,
        ``--bag``, ``--video`` and ``--rerun`` (those the command has), with what it reads.
        """
        named = {attr: getattr(args, attr, None) for _, attr, _ in OUTPUTS}
        return cls(
            overwrite=bool(getattr(args, "overwrite", False)),
            inputs=_paths(inputs),
            folders=_paths(folders),
            **{k: None if v is None else Path(v) for k, v in named.items()},
        )

    @property
    def reads(self) -> dict[str, tuple[Path, ...]]:
        """What the command reads, as the ``inputs`` and ``folders`` keywords of the checks."""
        return {"inputs": self.inputs, "folders": self.folders}

    def named(self) -> list[tuple[str, Path, str]]:
        """The outputs asked for: option, path, kind."""
        return [
            (option, getattr(self, attr), kind)
            for option, attr, kind in OUTPUTS
            if getattr(self, attr) is not None
        ]

    def check(self) -> OutputPlan:
        """Check every output, alone and against the others; returns the plan.

        Raises
        ------
        ConfigError
            The first unusable path, missing writer or collision, in one line.
        """
        self._check_apart()
        created = [] if self.out is None else [self.out]
        if self.out is not None:
            output_folder(self.out, "--out", reuse=self.overwrite, **self.reads)
        if self.record is not None:
            output_folder(self.record, "--record", **self.reads)
        if self.bag is not None:
            from hbvs.record.bag import check_bag_output

            check_bag_output(self.bag, **self.reads)
        if self.video is not None:
            output_file(
                self.video,
                "--video",
                VIDEO_OUT_SUFFIXES,
                **self.reads,
                created=created,
                overwrite=self.overwrite,
            )
            if importlib.util.find_spec("imageio_ffmpeg") is None:
                raise ConfigError("--video needs imageio-ffmpeg: pip install 'hbvs[video]'")
        if self.rerun is not None:
            from hbvs.record.rerun_log import check_rerun_output

            check_rerun_output(self.rerun, overwrite=self.overwrite, **self.reads, created=created)
        return self

    def _check_apart(self) -> None:
        """No two outputs at one path; nothing inside a sealed folder; files in the run folder
        itself, not in a subfolder of it that nothing creates.
        """
        for option, path, _ in self.named():
            check_path_text(path, option)
        outputs = [(option, path, _absolute(path), kind) for option, path, kind in self.named()]
        for i, (option, path, mine, _) in enumerate(outputs):
            for other, theirs_given, theirs, _kind in outputs[i + 1 :]:
                if mine == theirs:
                    raise ConfigError(
                        f"{other} {theirs_given} is also the {option} output: give each its "
                        "own path"
                    )
            for other, other_given, theirs, kind in outputs:
                if other == option or kind != "folder" or theirs not in mine.parents:
                    continue
                if other in SEALED:
                    raise ConfigError(
                        f"{option} {path} would be inside the {other} folder {other_given}, "
                        f"which holds its {other.lstrip('-')} alone: choose a path outside it"
                    )
                if other == "--out" and mine.parent != theirs and not mine.parent.is_dir():
                    raise ConfigError(
                        f"{option} {path}: its folder {path.parent} does not exist and the run "
                        f"makes only {other_given} itself; write it in {other_given} or create "
                        "the folder first"
                    )
