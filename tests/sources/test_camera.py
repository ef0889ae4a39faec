"""Image sources: recorded frames end with SourceEnded, bad frames are named (or skipped and
counted), timestamps are checked, and a camera that never opens gives up in time."""

from __future__ import annotations

import errno
import os
import socket
import subprocess
import sys
import threading

import cv2
import numpy as np
import pytest

from hbvs.core.errors import InputError, SourceEnded
from hbvs.record.frames import FrameRecorder
from hbvs.sources.camera import LatestFrame, VideoCaptureSource, open_camera
from hbvs.sources.frames import BadFrame, FolderSource


@pytest.fixture
def recording(tmp_path):
    rec = FrameRecorder(tmp_path / "rec")
    for k in range(3):
        rec.write(0.5 * k, np.full((8, 10, 3), 40 * k, np.uint8))
    rec.close()
    return tmp_path / "rec"


def test_a_recording_ends_with_source_ended(recording):
    src = FolderSource(recording)
    times = [src.read()[0] for _ in range(3)]
    assert times == [0.0, 0.5, 1.0]
    with pytest.raises(SourceEnded, match="end of the recorded frames"):
        src.read()


def test_a_corrupt_frame_is_named_or_skipped_and_counted(recording):
    (recording / "frame_000001.png").write_bytes(b"not an image")
    strict = FolderSource(recording)
    strict.read()
    with pytest.raises(BadFrame, match=r"frame_000001\.png is unreadable"):
        strict.read()
    assert "frame_000001.png" in strict.error
    lenient = FolderSource(recording, skip_bad=True)
    assert [lenient.read()[0] for _ in range(2)] == [0.0, 1.0]
    assert lenient.skipped == ["frame_000001.png"] and lenient.error is None
    with pytest.raises(SourceEnded):
        lenient.read()


def test_a_missing_frame_is_found_when_the_folder_opens(recording):
    (recording / "frame_000002.png").unlink()
    with pytest.raises(BadFrame, match=r"frame_000002\.png is missing"):
        FolderSource(recording)
    assert FolderSource(recording, skip_bad=True).skipped == ["frame_000002.png"]


@pytest.mark.parametrize(
    ("rows", "match"),
    [
        ("file,t_s\nframe_000000.png,nan\n", "not finite"),
        ("file,t_s\nframe_000000.png,later\n", "not a number"),
        ("file,t_s\n../x.png,0\n", "not a file name inside"),
        ("file,t_s\n/etc/hostname,0\n", "not a file name inside"),
        ("name,t\nframe_000000.png,0\n", "file,t_s"),
    ],
)
def test_bad_timestamps(recording, rows, match):
    (recording / "timestamps.csv").write_text(rows)
    with pytest.raises(InputError, match=match):
        FolderSource(recording)


def test_latest_frame_passes_the_end_of_a_recording_on(recording):
    src = LatestFrame(FolderSource(recording), timeout=5.0)
    seen = 0
    with pytest.raises(SourceEnded):
        for _ in range(10):
            src.read()
            seen += 1
    src.close()
    assert 1 <= seen <= 3


def test_a_pipe_nobody_writes_to_gives_up_in_time(tmp_path):
    fifo = tmp_path / "cam"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match=r"did not open within 0\.3 s"):
        VideoCaptureSource(str(fifo), timeout_s=0.3)
    try:  # let the blocked open return so that its thread ends
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
    except OSError as exc:
        assert exc.errno == errno.ENXIO


def test_a_file_opencv_cannot_decode_says_so_and_a_still_image_ends_after_one(tmp_path):
    """A damaged photo as the camera is named as undecodable, not as a camera that stopped;
    a good one gives its frame and then ends, as a recording does, saying how many it gave.
    """
    damaged = tmp_path / "photo.png"
    damaged.write_bytes(np.random.default_rng(3).integers(0, 256, 5000, np.uint8).tobytes())
    source = VideoCaptureSource(str(damaged))
    with pytest.raises(InputError, match=r"no frame could be decoded from .*photo\.png"):
        source.read()
    source.close()
    good = tmp_path / "good.png"
    cv2.imwrite(str(good), np.full((48, 64, 3), 128, np.uint8))
    source = VideoCaptureSource(str(good))
    assert source.read()[1].shape == (48, 64, 3)
    with pytest.raises(SourceEnded, match=r"good\.png' ended after 1 frame\(s\)$"):
        source.read()  # the end of a file is the end of a recording, not a lost camera
    source.close()


def test_empty_camera_specs_are_refused(tmp_path):
    for spec in ("", "  ", "a\0b"):
        with pytest.raises(InputError, match="names no camera"):
            open_camera(spec)


def test_recorded_frames_that_cannot_be_written_are_errors(tmp_path):
    rec = FrameRecorder(tmp_path / "rec")
    (tmp_path / "rec" / "frame_000000.png").mkdir()
    with pytest.raises(InputError, match="cannot write the recorded frame"):
        rec.write(0.0, np.zeros((4, 4, 3), np.uint8))
    rec.close()
    with pytest.raises(InputError, match="cannot record frames"):
        FrameRecorder("/proc/rec")
    assert cv2.imread(str(tmp_path / "rec" / "frame_000000.png")) is None


class SilentSource:
    """A camera whose frames never arrive; it may know why (a ROS 2 camera's tally)."""

    def __init__(self, why):
        self.why = why
        self.closed = threading.Event()

    def read(self):
        self.closed.wait(5.0)
        raise InputError("closed")

    def diagnosis(self):
        return self.why

    def close(self):
        self.closed.set()


@pytest.mark.parametrize("why", [None, "2 of 40 frames published on /image_raw arrived"])
def test_a_camera_that_falls_silent_says_why_when_its_source_knows(why):
    with LatestFrame(SilentSource(why), timeout=0.2) as frames:
        with pytest.raises(InputError) as err:
            frames.read()
    expected = "no fresh camera frame within 0.2 s"
    assert str(err.value) == (f"{expected}: {why}" if why else expected)


def test_a_stream_that_never_answers_gives_up_without_a_crash(tmp_path):
    """A server that accepts and stays silent: one message after the timeout, and the process
    ends normally (a capture thread still inside FFmpeg at exit used to abort it: exit 134)."""
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        url = f"http://127.0.0.1:{server.getsockname()[1]}/stream"
        code = (
            "from hbvs.sources.camera import VideoCaptureSource\n"
            f"VideoCaptureSource({url!r}, timeout_s=1.0)\n"
        )
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 1, res.stderr
    last = res.stderr.strip().splitlines()[-1]
    assert "did not open within 1 s" in last and "terminate" not in res.stderr
    assert not [line for line in res.stderr.splitlines() if line.startswith("[http")]
