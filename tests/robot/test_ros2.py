"""The ROS 2 adapter without a ROS 2 installation: one plain message."""

from __future__ import annotations

import sys

import pytest

from hbvs.cli import main
from hbvs.core.errors import RobotError

from ..support import one_line_error


def test_ros2_says_plainly_when_rclpy_is_missing(monkeypatch):
    from hbvs.robot.ros2 import Ros2Drive  # the modules themselves need no rclpy
    from hbvs.sources.ros2 import Ros2ImageSource

    monkeypatch.setitem(sys.modules, "rclpy", None)  # import rclpy now raises ImportError
    with pytest.raises(RobotError, match="rclpy is not installed"):
        Ros2Drive("/cmd_vel")
    with pytest.raises(RobotError, match="rclpy is not installed"):
        Ros2ImageSource("/image_raw/compressed", "/camera_info")


def test_hbvs_run_on_ros2_without_rclpy_is_one_line(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "rclpy", None)
    target = tmp_path / "target.png"
    code = main(["run", "--camera", "ros2", "--robot", "ros2", "--target", str(target)])
    assert code == 1
    assert "rclpy is not installed" in one_line_error(capsys)
