"""The camera sensor of real runs: frames that cannot be images end the run as camera lost."""

from __future__ import annotations

import time
import warnings

import numpy as np
import pytest

from hbvs.core.camera import Camera
from hbvs.core.errors import HbvsWarning
from hbvs.core.measurement import Measurement
from hbvs.runtime.loop import LoopTiming, run_loop
from hbvs.runtime.sensor import CameraSensor, FramePace, warn_if_slow
from hbvs.sources.frame_tally import FrameTally
from hbvs.vision.estimator import Estimate

from .test_loop import ConstantController, FakeDrive


class OneFrameSource:
    def __init__(self, frame):
        self.frame = frame

    def read(self):
        return 0.0, self.frame

    def close(self):
        pass


class NeverCalled:
    def estimate(self, image, t):
        raise AssertionError("an unusable frame reached the estimator")


@pytest.mark.parametrize(
    ("frame", "words"),
    [
        (None, "camera frame is None"),
        (np.zeros((4, 4, 2), np.uint8), "camera frame has shape"),
        (np.zeros((4, 4), np.int64), "camera frame has dtype int64"),
    ],
    ids=["None", "two channels", "int64"],
)
def test_an_unusable_frame_ends_the_run_as_camera_lost(frame, words):
    drive = FakeDrive()
    sensor = CameraSensor(OneFrameSource(frame), NeverCalled())
    res = run_loop(sensor, ConstantController(), drive, LoopTiming(0.1, 0, 60, 1))
    assert res.stop_reason == "camera lost" and words in res.message
    assert drive.applied == [] and drive.stops == 1


class TalliedSource(OneFrameSource):
    """A frame every read, and a tally of a camera publishing at ``hz`` for the last 3 s."""

    def __init__(self, frame, hz):
        super().__init__(frame)
        self.tally = FrameTally("/image_raw")
        now = time.monotonic()
        for k in range(round(3 * hz)):
            t = now - 3.0 + k / hz
            self.tally.info(t, stamp=t)
            self.tally.image(t, frame.nbytes)


class Blind:
    camera = None

    def estimate(self, image, t):
        return Estimate(Measurement.invalid(t, "no target"))


@pytest.mark.parametrize(("hz", "warned"), [(3.0, True), (9.0, False)])
def test_a_camera_slower_than_the_loop_is_said_once(hz, warned):
    frame = np.zeros((8, 8), np.uint8)
    sensor = CameraSensor(TalliedSource(frame, hz), Blind(), loop_hz=10.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(3):
            sensor.sense(0.0)
    said = [str(w.message) for w in caught if issubclass(w.category, HbvsWarning)]
    if warned:
        assert len(said) == 1 and "publishes 3 frames/s, slower than the loop's 10 Hz" in said[0]
    else:
        assert said == []
    assert sensor.camera_frames() == {
        "received": round(3 * hz),
        "published": round(3 * hz),
        "lost": 0,
    }
    assert CameraSensor(OneFrameSource(frame), Blind()).camera_frames() is None


class SizedBlind(Blind):
    camera = Camera.from_fov(320, 240, 60.0)


def test_frames_of_another_size_than_the_calibration_end_the_run_at_once():
    """A calibration that does not fit the camera: the first frame ends the run (a fault), it
    does not hold every frame and search."""
    drive = FakeDrive()
    sensor = CameraSensor(OneFrameSource(np.zeros((480, 640), np.uint8)), SizedBlind())
    res = run_loop(sensor, ConstantController(), drive, LoopTiming(0.1, 0, 60, 1))
    assert res.stop_reason == "camera lost" and res.iterations == 0
    assert "camera frame is 640x480 but the calibration is for 320x240" in res.message
    assert drive.applied == [] and drive.stops == 1


def test_warn_if_slow_is_for_sources_that_count_their_frames():
    # what hbvs repeat and teaching on a robot call on each frame (said once by the caller)
    frame = np.zeros((8, 8), np.uint8)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert warn_if_slow(TalliedSource(frame, 3.0), 10.0)
        assert not warn_if_slow(TalliedSource(frame, 9.0), 10.0)
        assert not warn_if_slow(OneFrameSource(frame), 10.0)  # counts nothing: cannot tell
    said = [str(w.message) for w in caught if issubclass(w.category, HbvsWarning)]
    assert len(said) == 1 and "lower --rate" in said[0]


def test_a_loop_slower_than_configured_does_not_blame_a_camera_that_keeps_pace_with_it():
    """A loop configured at 5 Hz that works 0.27 s between frames (a busy machine, or a camera
    driven in lockstep: a frame after each command) gets frames at 3.7 Hz: not the camera's
    fault. The same camera beside a loop that works 0.05 s between frames keeps it waiting."""
    frame = np.zeros((8, 8), np.uint8)
    busy, idle = FramePace(), FramePace()
    for _ in range(10):
        busy.add(0.27)
        idle.add(0.05)
    assert busy.own_hz() == pytest.approx(1 / 0.27) and idle.own_hz() == pytest.approx(20.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert not warn_if_slow(TalliedSource(frame, 3.7), 5.0, busy)
        assert warn_if_slow(TalliedSource(frame, 3.7), 5.0, idle)
        assert warn_if_slow(TalliedSource(frame, 3.7), 5.0, FramePace())  # no pace yet: the rate
    said = [str(w.message) for w in caught if issubclass(w.category, HbvsWarning)]
    assert len(said) == 2 and all("slower than the loop's 5 Hz" in line for line in said)


def test_the_pace_is_the_loop_s_time_between_reads_not_the_wait_inside_them():
    now = [0.0]

    class Slow(OneFrameSource):
        def read(self):
            now[0] += 0.06  # a camera that keeps each read waiting 60 ms
            return super().read()

    pace, source = FramePace(clock=lambda: now[0]), Slow(np.zeros((8, 8), np.uint8))
    for _ in range(5):
        pace.read(source)
        now[0] += 0.01  # the loop's own work: 10 ms
    assert pace.own_hz() == pytest.approx(100.0)  # the reads' waits not counted
