"""Saving a run's camera frames for ``hbvs replay``: a folder of PNGs and ``timestamps.csv``, in
the layout :class:`~hbvs.sources.frames.FolderSource` reads.
"""

from __future__ import annotations

import csv
from pathlib import Path

import cv2
import numpy as np

from hbvs.core.errors import ConfigError, InputError
from hbvs.core.lifetime import Closing
from hbvs.runtime.step import RunInfo, Step
from hbvs.sources.frames import TIMESTAMPS


class FrameRecorder(Closing):
    """Write frames to a folder with ``timestamps.csv``, as
    :class:`~hbvs.sources.frames.FolderSource` reads them.

    As an observer of a run it saves the image of every step that has one and an estimate
    (a frame the front end worked on); :meth:`write` saves any frame.

    Raises
    ------
    InputError
        The folder cannot be created, or a frame cannot be written.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            self._f = (self.folder / TIMESTAMPS).open("w", newline="", encoding="utf-8")
        except OSError as exc:
            raise InputError(f"cannot record frames in {self.folder}: {exc.strerror}") from None
        self._w = csv.writer(self._f)
        self._w.writerow(["file", "t_s"])
        self.count = 0

    def write(self, t: float, image: np.ndarray) -> None:
        """Save one frame (PNG, lossless) taken at ``t`` seconds."""
        name = f"frame_{self.count:06d}.png"
        if not cv2.imwrite(str(self.folder / name), image):
            raise InputError(f"cannot write the recorded frame {self.folder / name}")
        self._w.writerow([name, f"{t:.6f}"])
        self._f.flush()
        self.count += 1

    def start(self, run: RunInfo) -> None:
        """Nothing to do: the folder was made when the recorder was."""

    def step(self, step: Step) -> None:
        """Save the step's frame, if the front end worked on one."""
        if step.image is not None and step.estimate is not None:
            self.write(step.t, step.image)

    def close(self) -> None:
        """Close the timestamps file."""
        self._f.close()


class ReplayRecording:
    """A folder ``hbvs replay`` reads: ``frames/`` (every frame the front end worked on), the
    target image (``target.png``) and the camera's calibration (``camera.yaml``), written when
    the run starts.

    Parameters
    ----------
    folder : pathlib.Path
        The folder to fill (created if missing).
    """

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.frames: FrameRecorder | None = None

    def start(self, run: RunInfo) -> None:
        """Write the target image and the calibration; open the frames folder.

        Raises
        ------
        ConfigError
            The run has no target image (not the image fidelity).
        """
        from hbvs.core.camera_files import save_camera

        if run.target_image is None:
            raise ConfigError("recording frames needs the image fidelity")
        self.frames = FrameRecorder(self.folder / "frames")
        cv2.imwrite(str(self.folder / "target.png"), run.target_image)
        save_camera(run.camera, self.folder / "camera.yaml")

    def step(self, step: Step) -> None:
        """Save the step's frame, as :meth:`FrameRecorder.step`."""
        if self.frames is not None:
            self.frames.step(step)

    def close(self) -> None:
        """Close the frames' timestamps file."""
        if self.frames is not None:
            self.frames.close()
