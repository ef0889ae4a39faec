"""ROS 2 topic names: presets, namespaces, the spec syntax, camera_info beside the images."""

from __future__ import annotations

import pytest

from hbvs.core.errors import ConfigError
from hbvs.robot.ros2_topics import (
    PRESETS,
    Ros2Options,
    info_beside,
    is_compressed,
    is_ros2_spec,
    resolve,
)


def test_plain_defaults_are_cmd_vel_image_raw_and_camera_info():
    o = Ros2Options()
    assert o.command_topic("ros2") == "/cmd_vel"
    assert o.image_topic("ros2:") == "/image_raw"
    assert o.info_topic("ros2") == "/camera_info"


def test_the_epuck_ros2_preset_reads_jpeg_from_the_pi_puck():
    o = Ros2Options("epuck_ros2")
    assert o.command_topic() == "/cmd_vel"
    assert o.image_topic() == "/image_raw/compressed"
    assert is_compressed(o.image_topic())
    assert o.info_topic() == "/camera_info"


def test_the_webots_preset_with_a_namespace():
    o = Ros2Options("webots_epuck", "/epuck1/")
    assert o.command_topic() == "/epuck1/cmd_vel"
    assert o.image_topic() == "/epuck1/camera/image_color"
    assert not is_compressed(o.image_topic())
    assert o.info_topic() == "/epuck1/camera/camera_info"


def test_explicit_topics_win_and_absolute_ones_ignore_the_namespace():
    o = Ros2Options("webots_epuck", "robot")
    assert o.command_topic("ros2:/diff/cmd_vel") == "/diff/cmd_vel"
    assert o.command_topic("ros2:teleop/cmd_vel") == "/robot/teleop/cmd_vel"
    assert o.image_topic("ros2:cam/image_raw/compressed") == "/robot/cam/image_raw/compressed"
    assert o.info_topic("ros2:cam/image_raw/compressed") == "/robot/cam/camera_info"
    assert Ros2Options(camera_info="calib").info_topic("ros2:/x/img") == "/calib"


def test_specs_are_resolved_for_the_factories_and_others_left_alone():
    o = Ros2Options(namespace="ns")
    assert o.robot_spec("ros2") == "ros2:/ns/cmd_vel"
    assert o.camera_spec("ros2:image") == "ros2:/ns/image"
    assert o.robot_spec("epuck:/dev/rfcomm0") == "epuck:/dev/rfcomm0"
    assert o.camera_spec("0") == "0"
    assert is_ros2_spec("ros2") and is_ros2_spec("ros2:/x") and not is_ros2_spec("ros2x")


@pytest.mark.parametrize(
    ("image", "info"),
    [
        ("/image_raw", "/camera_info"),
        ("/image_raw/compressed", "/camera_info"),
        ("/camera/image_color", "/camera/camera_info"),
        ("/a/b/image_rect/compressed", "/a/b/camera_info"),
    ],
)
def test_camera_info_sits_beside_the_images(image, info):
    assert info_beside(image) == info


@pytest.mark.parametrize("bad", ["", "/", "a//b", "1robot", "cmd vel", "x/", "~/cmd_vel"])
def test_names_that_are_not_ros2_names_are_refused(bad):
    with pytest.raises(ConfigError, match="not a ROS 2 name"):
        resolve(bad)


def test_a_bad_namespace_or_preset_or_wait_is_refused():
    with pytest.raises(ConfigError, match="namespace"):
        Ros2Options(namespace="my robot")
    with pytest.raises(ConfigError, match="epuck_ros2, webots_epuck"):
        Ros2Options("turtlebot")
    with pytest.raises(ConfigError, match="positive"):
        Ros2Options(wait_s=0)
    assert set(PRESETS) == {"epuck_ros2", "webots_epuck"}
