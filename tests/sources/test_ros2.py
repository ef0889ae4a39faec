"""The calibration of a run: a file, or a ROS 2 camera's camera_info (the listener replaced)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from hbvs.cli import main
from hbvs.core.camera import Camera
from hbvs.core.camera_files import save_camera
from hbvs.core.errors import HbvsWarning, InputError
from hbvs.core.geometry import intrinsic_matrix
from hbvs.robot.ros2_topics import Ros2Options
from hbvs.sources import ros2 as sources_ros2
from hbvs.sources.ros2 import COMPARE_WAIT_S, open_ros2_camera, run_camera

from ..support import hbvs_warnings, one_line_error

CAM = Camera(640, 480, intrinsic_matrix(550.0, 550.0, 319.5, 239.5))


@pytest.fixture
def listener(monkeypatch):
    """Replace the ROS 2 image source: camera_info as ``answer["value"]`` says (an
    InputError: raised); record the waits (image topic, info topic, seconds) and the sources."""
    calls: list[tuple[str, str, float]] = []
    answer = {"value": (True, CAM)}
    opened = []

    class FakeSource:
        def __init__(self, topic, info_topic=None):
            self.topic, self.info_topic, self.closed = topic, info_topic, False
            opened.append(self)

        def camera(self, wait_s):
            calls.append((self.topic, self.info_topic, wait_s))
            if isinstance(answer["value"], InputError):
                raise answer["value"]
            return answer["value"]

        def close(self):
            self.closed = True

    monkeypatch.setattr(sources_ros2, "Ros2ImageSource", FakeSource)
    return calls, answer, opened


def test_without_ros2_the_file_is_read_and_nothing_listened_to(tmp_path, listener):
    calls, _, _ = listener
    path = save_camera(CAM, tmp_path / "cam.yaml")
    assert np.array_equal(run_camera(path, "0").K, CAM.K)
    assert calls == []
    with pytest.raises(InputError, match="--calibration is needed"):
        run_camera(None, "http://127.0.0.1:8080/stream")


def test_on_ros2_without_a_file_the_camera_info_is_the_calibration(listener):
    calls, _, opened = listener
    options = Ros2Options("epuck_ros2", "pi", wait_s=7.0)
    assert run_camera(None, "ros2", options) is CAM
    assert calls == [("/pi/image_raw/compressed", "/pi/camera_info", 7.0)]
    assert [s.closed for s in opened] == [True]


def test_no_camera_info_in_time_or_an_uncalibrated_one_is_one_clear_error(listener):
    _, answer, _ = listener
    answer["value"] = (False, None)
    with pytest.raises(InputError, match=r"no camera_info on /camera_info within 10 s"):
        run_camera(None, "ros2:/image_raw")
    answer["value"] = (True, None)
    with pytest.raises(InputError, match="not calibrated"):
        run_camera(None, "ros2:/image_raw")


def test_a_file_wins_over_camera_info_and_a_mismatch_is_one_warning(tmp_path, listener):
    calls, answer, _ = listener
    other = Camera(640, 480, intrinsic_matrix(600.0, 600.0, 319.5, 239.5))
    path = save_camera(other, tmp_path / "cam.yaml")
    with pytest.warns(HbvsWarning) as recorded:
        got = run_camera(path, "ros2", Ros2Options())
    caught = hbvs_warnings(recorded)
    assert np.array_equal(got.K, other.K)
    assert calls[0][2] == COMPARE_WAIT_S  # a short look only, the file is enough
    assert len(caught) == 1
    message = str(caught[0].message)
    assert "fx 600.0 in the calibration, 550.0 in camera_info" in message
    assert "/camera_info" in message
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning at all
        answer["value"] = (True, other.with_size(640, 480))
        run_camera(path, "ros2")
        answer["value"] = (False, None)
        run_camera(path, "ros2")


def test_the_topic_is_opened_once_for_the_calibration_and_the_frames(tmp_path, listener):
    calls, answer, opened = listener
    source, camera = open_ros2_camera(None, "ros2:/cam/image_raw", Ros2Options(wait_s=4.0))
    assert camera is CAM and opened == [source] and not source.closed
    assert calls == [("/cam/image_raw", "/cam/camera_info", 4.0)]
    answer["value"] = (True, None)  # an uncalibrated camera_info: the source is closed again
    with pytest.raises(InputError, match="not calibrated"):
        open_ros2_camera(None, "ros2:/cam/image_raw")
    assert opened[1].closed
    with pytest.raises(InputError, match="not a ROS 2 camera"):
        open_ros2_camera(None, "0")


def test_an_unusable_camera_info_is_an_error_without_a_file_and_a_warning_with_one(
    tmp_path, listener
):
    _, answer, _ = listener
    answer["value"] = InputError("the ROS 2 camera_info has the distortion model 'equidistant'")
    with pytest.raises(InputError, match="equidistant"):
        run_camera(None, "ros2")
    path = save_camera(CAM, tmp_path / "cam.yaml")
    with pytest.warns(HbvsWarning, match=r"equidistant.*: using the calibration .*cam\.yaml"):
        assert run_camera(path, "ros2") is not None


def test_hbvs_run_without_calibration_on_a_plain_camera_is_one_line(tmp_path, capsys):
    target = tmp_path / "target.png"
    target.write_bytes(b"")  # never read: the calibration is checked first
    code = main(["run", "--camera", "0", "--robot", "dry-run", "--target", str(target)])
    assert code == 1
    assert "--calibration is needed" in one_line_error(capsys)
