"""MP4 of a run: the camera view (with inlier matches) beside the path seen from above."""

from __future__ import annotations

import math
import os
import struct
from pathlib import Path

import cv2
import numpy as np

from hbvs.core.errors import ConfigError, OutputError
from hbvs.core.geometry import Pose
from hbvs.core.lifetime import Closing
from hbvs.sim.world import Wall


class TopDownView:
    """A top-down drawing of the wall, the target and the path so far (OpenCV, fast).

    Parameters
    ----------
    wall : Wall
        The wall, drawn as a thick line.
    start : Pose
        The start, which with the target and the wall sets the view's extent.
    size : int
        Side of the square panel, pixels.
    hfov : float
        Horizontal field of view (radians), drawn as two rays from the robot.
    """

    def __init__(self, wall: Wall, start: Pose, size: int, hfov: float) -> None:
        ends = wall.ends_xz()
        xs = [*ends[:, 0], 0.0, start.x]
        zs = [*ends[:, 1], 0.0, start.z]
        span = max(max(xs) - min(xs), max(zs) - min(zs)) * 1.15 + 0.05
        self.centre = np.array([(max(xs) + min(xs)) / 2, (max(zs) + min(zs)) / 2])
        self.scale = size / span
        self.size = size
        self.wall = ends
        self.hfov = hfov
        self.path: list[tuple[int, int]] = []

    def px(self, x: float, z: float) -> tuple[int, int]:
        """Panel pixel of a point of the x-z plane (x right, z up)."""
        u = (x - self.centre[0]) * self.scale + self.size / 2
        v = self.size / 2 - (z - self.centre[1]) * self.scale
        return int(round(u)), int(round(v))

    def draw(self, pose: Pose) -> np.ndarray:
        """The panel with the robot at ``pose`` (appended to the path)."""
        img = np.full((self.size, self.size, 3), 255, np.uint8)
        cv2.line(img, self.px(*self.wall[0]), self.px(*self.wall[1]), (70, 70, 70), 6)
        self.path.append(self.px(pose.x, pose.z))
        if len(self.path) > 1:
            cv2.polylines(
                img, [np.array(self.path, np.int32)], False, (200, 120, 30), 2, cv2.LINE_AA
            )
        cv2.drawMarker(img, self.px(0.0, 0.0), (0, 0, 0), cv2.MARKER_STAR, 18, 2)
        ray = 0.25
        for a, colour in (
            (pose.phi, (0, 0, 200)),
            (pose.phi + self.hfov / 2, (120, 170, 120)),
            (pose.phi - self.hfov / 2, (120, 170, 120)),
        ):
            tip = self.px(pose.x - ray * math.sin(a), pose.z + ray * math.cos(a))
            cv2.line(
                img, self.px(pose.x, pose.z), tip, colour, 2 if a == pose.phi else 1, cv2.LINE_AA
            )
        cv2.circle(img, self.px(pose.x, pose.z), 5, (0, 0, 200), -1, cv2.LINE_AA)
        return img


def mp4_complete(path: Path) -> bool:
    """Whether an MP4 file has its ``moov`` box (written last, at close: a file cut short by a
    full disk or a killed encoder has none and does not play), walking its top-level boxes.
    """
    try:
        with open(path, "rb") as f:
            while len(head := f.read(8)) == 8:
                size, kind = struct.unpack(">I4s", head)
                if kind == b"moov":
                    return True
                if size == 1:  # a 64-bit size follows
                    size = struct.unpack(">Q", f.read(8))[0] - 8
                if size < 8:  # 0: the box runs to the end of the file
                    return False
                f.seek(size - 8, 1)
    except OSError:
        return False
    return False


class VideoWriter(Closing):
    """Frames to an H.264 MP4 through imageio-ffmpeg (its bundled ffmpeg, kept quiet).

    A frame ffmpeg cannot take (it stopped: a full disk) ends the writing, not the run; at
    :meth:`close` a file that did not come out whole raises :class:`OutputError`.

    Raises
    ------
    ConfigError
        imageio-ffmpeg is not installed.
    """

    def __init__(self, path: Path, fps: float, size: tuple[int, int]) -> None:
        try:
            import imageio_ffmpeg
        except ImportError:
            raise ConfigError("--video needs imageio-ffmpeg: pip install 'hbvs[video]'") from None
        self.path = Path(path)
        self.size = size
        self._gen = imageio_ffmpeg.write_frames(
            str(self.path),
            size,
            fps=fps,
            codec="libx264",
            pix_fmt_in="rgb24",
            quality=7,
            macro_block_size=8,
            ffmpeg_log_level="quiet",  # hbvs says what went wrong, in one line
        )
        self._gen.send(None)
        self.frames = 0
        self.failed: str | None = None

    def write(self, bgr: np.ndarray) -> None:
        """Append one frame (BGR, of the writer's size)."""
        if self.failed is not None:
            return
        if (bgr.shape[1], bgr.shape[0]) != self.size:
            bgr = cv2.resize(bgr, self.size)
        try:
            self._gen.send(np.ascontiguousarray(bgr[:, :, ::-1]))
        except Exception as exc:  # ffmpeg went away (its own message is many lines)
            self.failed = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            return
        self.frames += 1

    def close(self) -> None:
        """Finish the file.

        Raises
        ------
        OutputError
            The file did not come out whole (it does not play): why, if known.
        """
        if self._gen is None:
            return
        gen, self._gen = self._gen, None
        try:
            gen.close()
        except Exception as exc:
            self.failed = self.failed or str(exc).splitlines()[0]
        if self.failed is None and mp4_complete(self.path):
            return
        why = self.failed or "the encoder could not finish it"
        if _disk_full(self.path):
            why = "no space left on device"
        raise OutputError(
            f"the video {self.path} is not complete ({why}; {self.frames} frames sent): it will "
            "not play; the run's other files are kept"
        )


def _disk_full(path: Path) -> bool:
    try:
        return os.statvfs(Path(path).parent).f_bavail == 0
    except OSError:
        return False


def compose(camera_panel: np.ndarray, top: np.ndarray, caption: str) -> np.ndarray:
    """Camera panel and top-down panel side by side, with a caption line."""
    h = max(camera_panel.shape[0], top.shape[0])
    left = cv2.copyMakeBorder(camera_panel, 0, h - camera_panel.shape[0], 0, 0, cv2.BORDER_CONSTANT)
    right = cv2.copyMakeBorder(
        top, 0, h - top.shape[0], 0, 0, cv2.BORDER_CONSTANT, value=(255, 255, 255)
    )
    frame = np.hstack([left, right])
    cv2.rectangle(frame, (0, 0), (frame.shape[1], 22), (0, 0, 0), -1)
    cv2.putText(
        frame, caption, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA
    )
    return frame
