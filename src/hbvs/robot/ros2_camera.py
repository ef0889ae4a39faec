"""The calibration of a run: a calibration file, or a ROS 2 camera's ``camera_info``.

With a ROS 2 camera (``--camera ros2[:TOPIC]``) the calibration file is optional: the camera's
``camera_info`` gives it. A file given explicitly wins; when the camera_info (if one arrives
within a short wait) disagrees with it, one warning line says how.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

from hbvs.core.camera import Camera
from hbvs.core.camera_files import load_camera
from hbvs.core.errors import InputError
from hbvs.robot.ros2_convert import describe_mismatch
from hbvs.robot.ros2_topics import Ros2Options, is_ros2_spec

#: With a calibration file, how long to wait for camera_info to compare it with, seconds.
COMPARE_WAIT_S = 2.0


def _warn(message: str) -> None:
    print(f"warning: {message}", file=sys.stderr)


def camera_info_calibration(
    camera_spec: str, options: Ros2Options, wait_s: float
) -> tuple[str, bool, Camera | None]:
    """Listen to the camera's image and camera_info topics for up to ``wait_s`` seconds.

    Returns the camera_info topic, whether a camera_info arrived, and its calibration
    (``None`` if it arrived uncalibrated). The image topic is subscribed too, since some
    drivers publish only while someone watches their images.
    """
    from hbvs.robot.ros2 import Ros2ImageSource

    info_topic = options.info_topic(camera_spec)
    source = Ros2ImageSource(options.image_topic(camera_spec), info_topic)
    try:
        arrived, camera = source.camera(wait_s)
    finally:
        source.close()
    return info_topic, arrived, camera


def run_camera(
    calibration: Path | None,
    camera_spec: str,
    options: Ros2Options | None = None,
    warn: Callable[[str], None] = _warn,
) -> Camera:
    """The calibration a run uses.

    Parameters
    ----------
    calibration : pathlib.Path or None
        The ``--calibration`` file, if given.
    camera_spec : str
        The ``--camera`` spec; ``ros2[:TOPIC]`` can supply the calibration itself.
    options : Ros2Options, optional
        Preset, namespace, camera_info topic and wait of a ROS 2 camera.
    warn : callable
        Takes the one-line warning of a calibration that disagrees with camera_info.

    Raises
    ------
    InputError
        No file and not a ROS 2 camera; or no calibrated camera_info within the wait.
    """
    ros2 = is_ros2_spec(camera_spec)
    if calibration is None and not ros2:
        raise InputError(
            "--calibration is needed: only a ROS 2 camera (--camera ros2[:TOPIC]) brings its "
            "own calibration (camera_info)"
        )
    options = options or Ros2Options()
    given = load_camera(calibration) if calibration is not None else None
    if not ros2:
        return given  # type: ignore[return-value]
    wait = COMPARE_WAIT_S if given is not None else options.wait_s
    topic, arrived, info = camera_info_calibration(camera_spec, options, wait)
    if given is not None:
        if info is not None and (diff := describe_mismatch(given, info)):
            warn(
                f"the calibration {calibration} differs from camera_info on {topic} ({diff}): "
                "using the file"
            )
        return given
    if not arrived:
        raise InputError(
            f"no camera_info on {topic} within {wait:g} s and no --calibration: pass "
            "--calibration FILE, --ros2-camera-info TOPIC, or check the camera driver runs"
        )
    if info is None:
        raise InputError(
            f"the camera_info on {topic} says the camera is not calibrated (k[0] = 0): "
            "calibrate it (hbvs calibrate) and pass --calibration FILE"
        )
    return info
