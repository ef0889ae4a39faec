"""The calibration of a run: a file, or a ROS 2 camera's camera_info (the listener replaced)."""

from __future__ import annotations

import numpy as np
import pytest

from hbvs.cli import main
from hbvs.core.camera import Camera
from hbvs.core.camera_files import save_camera
from hbvs.core.errors import InputError
from hbvs.core.geometry import intrinsic_matrix
from hbvs.robot import ros2_camera
from hbvs.robot.ros2_camera import COMPARE_WAIT_S, run_camera
from hbvs.robot.ros2_topics import Ros2Options

from ..support import one_line_error

CAM = Camera(640, 480, intrinsic_matrix(550.0, 550.0, 319.5, 239.5))


@pytest.fixture
def listener(monkeypatch):
    """Replace the camera_info listener; record what it was asked."""
    calls: list[tuple[str, str, float]] = []
    answer = {"value": (True, CAM)}

    def fake(spec, options, wait_s):
        calls.append((spec, options.info_topic(spec), wait_s))
        return (options.info_topic(spec), *answer["value"])

    monkeypatch.setattr(ros2_camera, "camera_info_calibration", fake)
    return calls, answer


def test_without_ros2_the_file_is_read_and_nothing_listened_to(tmp_path, listener):
    calls, _ = listener
    path = save_camera(CAM, tmp_path / "cam.yaml")
    assert np.array_equal(run_camera(path, "0").K, CAM.K)
    assert calls == []
    with pytest.raises(InputError, match="--calibration is needed"):
        run_camera(None, "http://127.0.0.1:8080/stream")


def test_on_ros2_without_a_file_the_camera_info_is_the_calibration(listener):
    calls, _ = listener
    options = Ros2Options("epuck_ros2", "pi", wait_s=7.0)
    assert run_camera(None, "ros2", options) is CAM
    assert calls == [("ros2", "/pi/camera_info", 7.0)]


def test_no_camera_info_in_time_or_an_uncalibrated_one_is_one_clear_error(listener):
    _, answer = listener
    answer["value"] = (False, None)
    with pytest.raises(InputError, match=r"no camera_info on /camera_info within 10 s"):
        run_camera(None, "ros2:/image_raw")
    answer["value"] = (True, None)
    with pytest.raises(InputError, match="not calibrated"):
        run_camera(None, "ros2:/image_raw")


def test_a_file_wins_over_camera_info_and_a_mismatch_is_one_warning(tmp_path, listener):
    calls, answer = listener
    other = Camera(640, 480, intrinsic_matrix(600.0, 600.0, 319.5, 239.5))
    path = save_camera(other, tmp_path / "cam.yaml")
    warnings: list[str] = []
    got = run_camera(path, "ros2", Ros2Options(), warn=warnings.append)
    assert np.array_equal(got.K, other.K)
    assert calls[0][2] == COMPARE_WAIT_S  # a short look only, the file is enough
    assert len(warnings) == 1
    assert "fx 600.0 in the calibration, 550.0 in camera_info" in warnings[0]
    assert "/camera_info" in warnings[0]
    warnings.clear()
    answer["value"] = (True, other.with_size(640, 480))
    run_camera(path, "ros2", warn=warnings.append)
    answer["value"] = (False, None)
    run_camera(path, "ros2", warn=warnings.append)
    assert warnings == []


def test_hbvs_run_without_calibration_on_a_plain_camera_is_one_line(tmp_path, capsys):
    target = tmp_path / "target.png"
    target.write_bytes(b"")  # never read: the calibration is checked first
    code = main(["run", "--camera", "0", "--robot", "dry-run", "--target", str(target)])
    assert code == 1
    assert "--calibration is needed" in one_line_error(capsys)
