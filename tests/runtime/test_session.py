"""The camera sensor of real runs: frames that cannot be images end the run as camera lost."""

from __future__ import annotations

import numpy as np
import pytest

from hbvs.runtime.loop import LoopTiming, run_loop
from hbvs.runtime.session import CameraSensor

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


def test_the_status_line_shows_the_mean_rate_so_far():
    import io

    from hbvs.control.base import Command, Status
    from hbvs.runtime.session import status_line

    out = io.StringIO()
    show = status_line(out)
    show(0, 0.0, Command(0.0, 0.0, Status.RUNNING, ""))
    show(20, 10.0, Command(0.02, -0.1, Status.RUNNING, "approach"))
    first, second = out.getvalue().split("\r")[1:]
    assert "- Hz" in first
    assert "  2.0 Hz" in second and "v +0.020 m/s" in second and "w -0.100 rad/s" in second
