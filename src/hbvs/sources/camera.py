"""Cameras for real runs: OpenCV ``VideoCapture`` specs, the e-puck's own camera, a ROS 2 topic
or a recorded frame folder by spec; and a capture thread that always hands out the freshest frame.

Every source has ``read() -> (t, image)`` (``t`` in seconds, the source's clock) and
``close()``; ``read`` raises :class:`~hbvs.core.errors.SourceEnded` at the end of a recording
and :class:`~hbvs.core.errors.InputError` when the source is lost. Cameras, files, pipes and
streams open with a timeout (:data:`OPEN_TIMEOUT_S`).
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from hbvs.core.errors import InputError, SourceEnded
from hbvs.core.lifetime import Closing
from hbvs.sources.frames import FIX_REMEDY, FolderSource


class Source(Protocol):
    """Anything that yields timestamped images."""

    def read(self) -> tuple[float, np.ndarray]:
        """The next image and its time (seconds)."""
        ...

    def close(self) -> None:
        """Release the device."""
        ...


#: Seconds a camera, file, pipe or stream has to open, and (streams) to deliver a frame.
OPEN_TIMEOUT_S = 10.0


#: FFmpeg (inside OpenCV) prints its own lines (``[tcp @ 0x...] Connection ... failed``) unless
#: told to be quiet; hbvs says what went wrong itself. Read when OpenCV first uses FFmpeg.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # AV_LOG_QUIET
#: How much longer than FFmpeg's own open timeout the helper thread is waited for, seconds:
#: FFmpeg gives up first, so that no thread is left inside it when the process exits (one that
#: returns into a finalising interpreter aborts the process).
OPEN_GRACE_S = 3.0


def _open_capture(spec: str, timeout_s: float) -> cv2.VideoCapture:
    """``cv2.VideoCapture(spec)`` that gives up after ``timeout_s`` (a pipe with no writer, a
    stream that never answers): FFmpeg's own timeout is ``timeout_s``, and the open runs in a
    helper thread waited for :data:`OPEN_GRACE_S` longer, which is left behind, blocked, when it
    does not return even then (a pipe with no writer; it cannot hold the process open).
    """
    target: int | str = int(spec) if spec.isdigit() else spec
    backend = cv2.CAP_GSTREAMER if "!" in spec else cv2.CAP_ANY
    ms = int(timeout_s * 1000)
    params = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, ms, cv2.CAP_PROP_READ_TIMEOUT_MSEC, ms]
    box: list[cv2.VideoCapture] = []

    def open_it() -> None:
        level = cv2.utils.logging.getLogLevel()
        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
        try:
            box.append(cv2.VideoCapture(target, backend, params))
        except cv2.error:
            pass
        finally:
            cv2.utils.logging.setLogLevel(level)

    worker = threading.Thread(target=open_it, name="camera-open", daemon=True)
    started = time.monotonic()
    worker.start()
    worker.join(timeout_s + OPEN_GRACE_S)
    timed_out = time.monotonic() - started >= timeout_s
    if worker.is_alive() or (timed_out and not (box and box[0].isOpened())):
        raise InputError(
            f"the camera {spec!r} did not open within {timeout_s:g} s (a pipe nobody writes to, "
            "or a stream that does not answer?)"
        )
    if not box or not box[0].isOpened():
        raise InputError(_why_not_open(spec))
    return box[0]


def _why_not_open(spec: str) -> str:
    """The one line for a capture that did not open: a file that is missing or empty says so."""
    path = Path(spec)
    looks_like_file = "://" not in spec and "!" not in spec and not spec.isdigit()
    if looks_like_file and path.is_file() and path.stat().st_size == 0:
        return f"the camera file {spec!r} is empty: give a photo, a video or a folder of frames"
    if looks_like_file and not path.exists() and (path.suffix or os.sep in spec):
        return f"no such file or folder: {spec!r} (give a device index, a file, a URL or a folder)"
    return f"cannot open the camera {spec!r}: check the device index, file, URL or pipeline"


class VideoCaptureSource(Closing):
    """Any OpenCV ``VideoCapture`` spec: a device index (``"0"``), a file, a URL (MJPEG over
    HTTP, RTSP) or a GStreamer pipeline. Opening gives up after ``timeout_s`` (default
    :data:`OPEN_TIMEOUT_S`); network streams also give up on a frame after that long.

    Raises
    ------
    InputError
        The capture cannot be opened, or does not open in time.
    """

    def __init__(
        self,
        spec: str,
        width: int | None = None,
        height: int | None = None,
        timeout_s: float | None = None,
    ) -> None:
        self.spec = spec
        self.cap = _open_capture(spec, OPEN_TIMEOUT_S if timeout_s is None else timeout_s)
        if width:
            self.cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
        if height:
            self.cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        self._t0 = time.monotonic()
        self._frames = 0

    def read(self) -> tuple[float, np.ndarray]:
        """The next frame; raises :class:`InputError` when the camera stops delivering, or
        gives no frame at all (a file OpenCV opens but cannot decode says so), and
        :class:`~hbvs.core.errors.SourceEnded` at the end of a file (a photo, a video).
        """
        ok, frame = self.cap.read()
        if not ok or frame is None:
            if self._frames and Path(self.spec).is_file():  # a still image, a video file
                raise SourceEnded(f"the file {self.spec!r} ended after {self._frames} frame(s)")
            raise InputError(self._why_no_frame())
        self._frames += 1
        return time.monotonic() - self._t0, frame

    def _why_no_frame(self) -> str:
        """The one line for a read that gave nothing, by what the spec is and how far it got."""
        if self._frames:
            return f"the camera {self.spec!r} stopped delivering frames after {self._frames}"
        if Path(self.spec).is_file():
            return (
                f"no frame could be decoded from {self.spec!r}: it is not an image or video "
                "OpenCV reads (a damaged, empty or cut-short file?)"
            )
        return (
            f"the camera {self.spec!r} opened but gave no frame: is another program using it, "
            "or is its stream empty?"
        )

    def close(self) -> None:
        """Release the capture."""
        self.cap.release()


class EpuckCameraSource(Closing):
    """The e-puck's own camera over the link ``--robot`` opened: serial (binary ``-I``, RGB565,
    <= 4056 bytes) or the e-puck2's WiFi stream (160x120 colour frames).
    """

    def __init__(self, link: object) -> None:
        self.link = link
        self._t0 = time.monotonic()

    def read(self) -> tuple[float, np.ndarray]:
        """One frame from the robot."""
        image = self.link.get_image()  # type: ignore[attr-defined]
        return time.monotonic() - self._t0, image

    def close(self) -> None:
        """The link is closed by its owner."""


class LatestFrame(Closing):
    """Capture in its own thread; :meth:`read` returns the freshest frame and drops stale ones.

    ``read`` waits for a frame newer than the last one returned (at most ``timeout`` seconds),
    so the loop never works twice on the same image and never falls behind the camera. When
    it waits in vain and the source can say why (its ``diagnosis()``: frames lost on the way,
    a ROS 2 camera), the message says it too.

    Parameters
    ----------
    source : Source
        The camera.
    timeout : float
        Seconds ``read`` waits for a fresh frame before raising :class:`InputError`.
    """

    def __init__(self, source: Source, timeout: float = 2.0) -> None:
        self.source = source
        self.timeout = timeout
        self._cond = threading.Condition()
        self._frame: tuple[float, np.ndarray] | None = None
        self._arrival = 0.0
        #: ``time.monotonic()`` when the frame :meth:`read` last returned reached this process.
        self.arrived_s = 0.0
        self._seq = 0
        self._taken = 0
        self.dropped = 0
        self._error: Exception | None = None
        #: The source's :class:`~hbvs.sources.frame_tally.FrameTally`, if it keeps one.
        self.tally = getattr(source, "tally", None)
        self._running = True
        self._thread = threading.Thread(target=self._run, name="capture", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while self._running:
            try:
                frame = self.source.read()
            except Exception as exc:
                with self._cond:
                    self._error = exc
                    self._cond.notify_all()
                return
            with self._cond:
                if self._seq > self._taken:
                    self.dropped += 1
                self._frame = frame
                self._arrival = time.monotonic()
                self._seq += 1
                self._cond.notify_all()

    def read(self) -> tuple[float, np.ndarray]:
        """The freshest frame not yet returned."""
        with self._cond:
            ok = self._cond.wait_for(
                lambda: self._seq > self._taken or self._error is not None, self.timeout
            )
            if self._seq > self._taken and self._frame is not None:
                self._taken = self._seq
                self.arrived_s = self._arrival
                return self._frame
            if isinstance(self._error, InputError):  # SourceEnded stays an end, not a loss
                raise type(self._error)(str(self._error))
            if self._error is not None:
                raise InputError(str(self._error))
            if not ok:
                why = self._diagnosis()
                raise InputError(
                    f"no fresh camera frame within {self.timeout:g} s" + (f": {why}" if why else "")
                )
            raise InputError("the camera stopped")

    def _diagnosis(self) -> str | None:
        diagnosis = getattr(self.source, "diagnosis", None)
        return diagnosis() if callable(diagnosis) else None

    def close(self) -> None:
        """Stop the capture thread and the source."""
        self._running = False
        self._thread.join(timeout=self.timeout)
        self.source.close()


def open_camera(spec: str, link: object | None = None) -> Source:
    """A source from a spec: ``epuck`` (the robot's camera, needs its link), ``ros2:TOPIC``
    (a ROS 2 image topic), a folder of frames, or anything OpenCV's ``VideoCapture`` opens.

    Raises
    ------
    InputError
        An empty spec, or a camera that cannot be opened (in time).
    """
    if not spec.strip() or "\0" in spec:
        raise InputError(f"--camera {spec!r} names no camera: give an index, file, URL or folder")
    if spec == "epuck":
        if link is None:
            raise InputError(
                "--camera epuck needs an e-puck robot (--robot epuck:PORT or epuck2:HOST)"
            )
        return EpuckCameraSource(link)
    if spec.startswith("ros2:"):
        from hbvs.sources.ros2 import Ros2ImageSource

        return Ros2ImageSource(spec.removeprefix("ros2:") or "/image_raw")
    path = Path(spec)
    if path.is_dir():  # no --skip-bad-frames where a folder is a camera
        return FolderSource(path, remedy=FIX_REMEDY)
    return VideoCaptureSource(spec)


#: The e-puck camera window ``hbvs run --camera epuck`` asks for: grey, 80x50, zoom 8 (4000 bytes).
EPUCK_WINDOW = (0, 80, 50, 8)


def open_live_camera(spec: str, link: object | None = None, fresh: bool = True) -> Source:
    """A camera for a run: :func:`open_camera`, the e-puck's window set, and (unless ``fresh``
    is off, or the source is a folder of frames) a capture thread handing out the freshest frame.
    """
    src = open_camera(spec, link)
    if spec == "epuck" and hasattr(link, "set_camera"):  # the e-puck2 WiFi link has none
        link.set_camera(*EPUCK_WINDOW)
    return src if isinstance(src, FolderSource) or not fresh else LatestFrame(src)
