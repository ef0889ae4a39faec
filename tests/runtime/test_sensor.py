"""The camera sensor of real runs: frames that cannot be images end the run as camera lost."""

from __future__ import annotations

import numpy as np
import pytest

from hbvs.runtime.loop import LoopTiming, run_loop
from hbvs.runtime.sensor import CameraSensor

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
