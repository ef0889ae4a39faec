"""One calibration choice for live ROS 2 cameras and bags, its warnings through ``warnings``,
and the command line showing each as one ``warning:`` line."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest

from hbvs.cli import main
from hbvs.core.camera import Camera
from hbvs.core.camera_files import save_camera
from hbvs.core.errors import HbvsWarning, InputError
from hbvs.robot.ros2_topics import Ros2Options
from hbvs.sources import bag_msgs as msgs
from hbvs.sources import ros2 as sources_ros2
from hbvs.sources.bag import BAG_REMEDY, bag_camera
from hbvs.sources.ros2 import LIVE_REMEDY, choose_calibration, run_camera

from ..bags import CAMERA, frames, image_bag, image_msg, info_msg, write_bag
from ..support import hbvs_warnings

OTHER = Camera.from_fov(64, 48, 40.0)
SPEC = "ros2:/cam/image_raw"  # camera_info beside it: /cam/camera_info, as in the bags
IN_BAG = "/cam/camera_info in the bag"


def _live(monkeypatch, found: bool, info):
    """A ROS 2 camera (no ROS 2 needed) whose camera_info is ``(found, info)``."""

    class FakeSource:
        def __init__(self, topic, info_topic=None):
            self.info_topic = info_topic

        def camera(self, wait_s):
            return found, info

        def close(self):
            pass

    monkeypatch.setattr(sources_ros2, "Ros2ImageSource", FakeSource)


def _uncalibrated_bag(path):
    info = info_msg()
    info.k[:] = 0.0
    image = image_msg(frames(1)[0], 0, "mono8")
    return write_bag(
        path,
        [("/cam/image_raw", msgs.IMAGE, 0, image), ("/cam/camera_info", msgs.CAMERA_INFO, 0, info)],
    )


def test_the_rules_of_the_choice():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # agreeing, or nothing to compare with: no warning
        assert choose_calibration(OTHER, "f.yaml", True, OTHER, "/ci", "R") is OTHER
        assert choose_calibration(OTHER, "f.yaml", False, None, "/ci", "R") is OTHER
        assert choose_calibration(OTHER, "f.yaml", True, None, "/ci", "R") is OTHER
        assert choose_calibration(None, None, True, CAMERA, "/ci", "R") is CAMERA
    with pytest.warns(HbvsWarning) as recorded:
        assert choose_calibration(OTHER, "f.yaml", True, CAMERA, "/ci", "R") is OTHER
    caught = hbvs_warnings(recorded)
    assert len(caught) == 1
    assert str(caught[0].message).startswith(
        "the calibration f.yaml differs from camera_info on /ci"
    )
    assert str(caught[0].message).endswith("): using the file")
    with pytest.raises(
        InputError, match=r"^no camera_info on /ci within 3 s and no --calibration: pass R$"
    ):
        choose_calibration(None, None, False, None, "/ci", "R", 3.0)
    with pytest.raises(
        InputError, match=r"^the camera_info on /ci says the camera is not calibrated"
    ):
        choose_calibration(None, None, True, None, "/ci", "R")
    bad = InputError("the camera_info is equidistant")
    with pytest.raises(InputError, match="equidistant"):
        choose_calibration(None, None, True, bad, "/ci", "R")
    with pytest.warns(
        HbvsWarning, match=r"^the camera_info is equidistant: using the calibration f"
    ):
        assert choose_calibration(OTHER, "f.yaml", True, bad, "/ci", "R") is OTHER


def test_live_cameras_and_bags_share_the_choice_and_its_messages(tmp_path, monkeypatch, open_bag):
    other = save_camera(OTHER, tmp_path / "other.yaml")
    bag = open_bag(image_bag(tmp_path / "bag", frames(2)))
    _live(monkeypatch, True, CAMERA)
    with pytest.warns(HbvsWarning) as recorded:
        live_camera = run_camera(other, SPEC)
    live = hbvs_warnings(recorded)
    with pytest.warns(HbvsWarning) as recorded:
        bag_cam = bag_camera(other, bag)
    from_bag = hbvs_warnings(recorded)
    assert len(live) == len(from_bag) == 1
    assert np.array_equal(live_camera.K, bag_cam.K) and np.allclose(bag_cam.K, OTHER.K)
    live_text = str(live[0].message)
    assert "differs from camera_info on /cam/camera_info (" in live_text
    assert str(from_bag[0].message) == live_text.replace("/cam/camera_info", IN_BAG)
    assert np.array_equal(run_camera(None, SPEC).K, bag_camera(None, bag).K)
    bag.close()

    _live(monkeypatch, True, None)  # uncalibrated camera_info
    with pytest.raises(InputError) as live_error:
        run_camera(None, SPEC)
    with pytest.raises(InputError) as bag_error:
        bag_camera(None, open_bag(_uncalibrated_bag(tmp_path / "uncal")))
    assert "not calibrated" in str(live_error.value)
    assert str(bag_error.value) == str(live_error.value).replace("/cam/camera_info", IN_BAG)

    _live(monkeypatch, False, None)  # no camera_info
    with pytest.raises(InputError) as live_error:
        run_camera(None, SPEC, Ros2Options(wait_s=4.0))
    with pytest.raises(InputError) as bag_error:
        bag_camera(None, open_bag(image_bag(tmp_path / "none", frames(2), info=False)))
    assert str(live_error.value) == (
        f"no camera_info on /cam/camera_info within 4 s and no --calibration: pass {LIVE_REMEDY}"
    )
    assert str(bag_error.value) == (
        f"no camera_info on {IN_BAG} and no --calibration: pass {BAG_REMEDY}"
    )


def test_a_disagreement_is_one_warning_and_on_the_command_line_one_line(tmp_path, capsys, open_bag):
    bag_path = image_bag(tmp_path / "bag", frames(2))
    other = save_camera(OTHER, tmp_path / "other.yaml")
    with pytest.warns(HbvsWarning) as recorded:
        bag_camera(other, open_bag(bag_path))
    caught = hbvs_warnings(recorded)
    assert len(caught) == 1
    cv2.imwrite(str(tmp_path / "target.png"), frames(1)[0])
    args = ["replay", str(bag_path), "--target", str(tmp_path / "target.png")]
    main([*args, "--calibration", str(other), "--out", str(tmp_path / "out"), "--json"])
    err = capsys.readouterr().err.splitlines()
    assert [line for line in err if "warning" in line.lower()] == [f"warning: {caught[0].message}"]
