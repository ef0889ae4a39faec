"""ROS 2 images, and the calibration of a run: a calibration file, or the camera's ``camera_info``.

:class:`Ros2ImageSource` reads a ``sensor_msgs/Image`` or ``CompressedImage`` topic and (if
asked) its ``camera_info``; ``rclpy`` is needed only when one is opened
(:mod:`hbvs.robot.ros2` starts it and chooses the quality of service).

With a ROS 2 camera (``--camera ros2[:TOPIC]``) the calibration file is optional: the camera's
``camera_info`` gives it. :func:`choose_calibration` holds the rules, for live cameras and bags
(:func:`hbvs.sources.bag.bag_camera`) alike: a file given explicitly wins, and a camera_info
that disagrees with it gives one :class:`~hbvs.core.errors.HbvsWarning`; without a file, the
camera_info must be there and calibrated. :func:`open_ros2_camera` subscribes once and returns
both the source and the calibration.
"""

from __future__ import annotations

import threading
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.camera_files import load_camera
from hbvs.core.errors import HbvsWarning, InputError
from hbvs.core.lifetime import Closing
from hbvs.robot.ros2 import _qos, _rclpy, publishers_all_reliable
from hbvs.robot.ros2_convert import (
    camera_from_info,
    compressed_to_array,
    describe_mismatch,
    image_to_array,
)
from hbvs.robot.ros2_topics import Ros2Options, is_compressed, is_ros2_spec
from hbvs.sources.frame_tally import FrameTally, loss_message

#: With a calibration file, how long to wait for camera_info to compare it with, seconds.
COMPARE_WAIT_S = 2.0

#: What to do when a live camera gives no camera_info (the end of the error message).
LIVE_REMEDY = "--calibration FILE, --ros2-camera-info TOPIC, or check the camera driver runs"


def choose_calibration(
    given: Camera | None,
    given_name: object,
    found: bool,
    info: Camera | InputError | None,
    where: str,
    remedy: str,
    waited_s: float | None = None,
) -> Camera:
    """The calibration to use: a given file, or a camera_info (live or in a bag).

    Parameters
    ----------
    given : Camera or None
        The ``--calibration`` file's calibration, if one was given.
    given_name : object
        The file, as the messages name it.
    found : bool
        Whether a camera_info arrived (is in the bag).
    info : Camera, InputError or None
        Its calibration; ``None``: it says the camera is not calibrated (``k[0] == 0``); an
        :class:`InputError`: it is not a usable calibration (why).
    where : str
        The camera_info's topic as the messages name it, e.g. ``/cam/camera_info in the bag``.
    remedy : str
        What to pass when there is no camera_info and no file (the end of that message).
    waited_s : float, optional
        How long the camera_info was waited for (said when none arrived).

    Returns
    -------
    Camera
        The file's calibration when given (a camera_info that disagrees with it, or cannot be
        used, gives one :class:`HbvsWarning`), else the camera_info's.

    Raises
    ------
    InputError
        No file, and no camera_info, an uncalibrated one, or one that cannot be used.
    """
    if given is not None:
        if isinstance(info, InputError):
            warnings.warn(f"{info}: using the calibration {given_name}", HbvsWarning, stacklevel=3)
        elif info is not None and (diff := describe_mismatch(given, info)):
            warnings.warn(
                f"the calibration {given_name} differs from camera_info on {where} ({diff}): "
                "using the file",
                HbvsWarning,
                stacklevel=3,
            )
        return given
    if not found:
        within = "" if waited_s is None else f" within {waited_s:g} s"
        raise InputError(f"no camera_info on {where}{within} and no --calibration: pass {remedy}")
    if isinstance(info, InputError):
        raise info
    if info is None:
        raise InputError(
            f"the camera_info on {where} says the camera is not calibrated (k[0] = 0): "
            "calibrate it (hbvs calibrate) and pass --calibration FILE"
        )
    return info


class Ros2ImageSource(Closing):
    """Images from a ``sensor_msgs/Image`` or ``CompressedImage`` topic, and its camera_info.

    A topic ending in ``/compressed`` is read as ``CompressedImage`` (JPEG, PNG), any other as
    ``Image`` (``rgb8``, ``bgr8``, ``rgba8``, ``bgra8``, ``mono8``, ``mono16``). Only the newest
    message is kept and decoded when :meth:`read` hands it out.

    Parameters
    ----------
    topic : str
        Image topic.
    info_topic : str, optional
        ``sensor_msgs/CameraInfo`` topic; ``None``: not subscribed.
    timeout : float
        Seconds :meth:`read` waits for a new image before raising :class:`InputError`.
    discover_s : float
        How long to look for the image topic's publishers (to choose the reliability), seconds.
    """

    def __init__(
        self,
        topic: str = "/image_raw",
        info_topic: str | None = None,
        timeout: float = 3.0,
        discover_s: float = 5.0,
    ) -> None:
        rclpy = _rclpy()
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image

        self.topic = topic
        self.info_topic = info_topic
        self.timeout = timeout
        self.compressed = is_compressed(topic)
        self.node = rclpy.create_node("hbvs_camera")
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(self.node)
        self._lock = threading.Lock()
        self._msg: Any = None
        self._info: Any = None
        self._fresh = False
        #: Frames received against frames published (:class:`FrameTally`).
        self.tally = FrameTally(topic)
        kind = CompressedImage if self.compressed else Image
        self.reliable = publishers_all_reliable(self.node, topic, discover_s)
        qos = _qos(self.reliable, 2)
        events = _lost_events(self._on_lost)
        try:
            self.node.create_subscription(kind, topic, self._on_image, qos, event_callbacks=events)
        except Exception:  # a middleware without lost-message events: camera_info still counts
            self.node.create_subscription(kind, topic, self._on_image, qos)
        if info_topic:
            self.node.create_subscription(CameraInfo, info_topic, self._on_info, _qos(False, 2))

    def _on_image(self, msg: Any) -> None:
        with self._lock:
            self._msg = msg
            self._fresh = True
            self.tally.image(time.monotonic(), len(msg.data))

    def _on_info(self, msg: Any) -> None:
        with self._lock:
            self._info = msg
            self.tally.info(time.monotonic(), _stamp(msg))

    def _on_lost(self, info: Any) -> None:
        with self._lock:
            self.tally.lost(time.monotonic(), int(info.total_count_change))

    def _check_loss(self) -> None:
        with self._lock:
            loss = self.tally.loss(time.monotonic())
        if loss is not None:
            raise InputError(loss_message(self.topic, loss))

    def _spin_until(
        self, ready: Callable[[], bool], seconds: float, watch_loss: bool = False
    ) -> bool:
        end = time.monotonic() + seconds
        while not ready():
            if watch_loss:
                self._check_loss()
            if time.monotonic() >= end:
                return False
            self._executor.spin_once(timeout_sec=0.05)
        return True

    def read(self) -> tuple[float, np.ndarray]:
        """The next image (its header stamp in seconds, the image).

        Raises
        ------
        InputError
            Most frames published over the tally's window were lost (how many, and what to
            do); none arrived within ``timeout``; it cannot be decoded.
        """
        if not self._spin_until(lambda: self._fresh, self.timeout, watch_loss=True):
            with self._lock:
                loss = self.tally.window(time.monotonic())
            if loss.lost:
                raise InputError(loss_message(self.topic, loss))
            kind = "CompressedImage" if self.compressed else "Image"
            raise InputError(
                f"no image on the ROS 2 topic {self.topic} ({kind}) within {self.timeout:g} s: "
                "check the topic name and namespace ('ros2 topic list -t')"
            )
        with self._lock:
            msg, self._fresh = self._msg, False
        self._check_loss()
        image = compressed_to_array(msg) if self.compressed else image_to_array(msg)
        return _stamp(msg), image

    def diagnosis(self) -> str | None:
        """What the tally says of the frames missing over its window (how many arrived of how
        many published, and the remedy), or ``None`` when none is known lost.
        """
        with self._lock:
            loss = self.tally.window(time.monotonic())
        return loss_message(self.topic, loss) if loss.lost else None

    def camera(self, wait_s: float) -> tuple[bool, Camera | None]:
        """Wait up to ``wait_s`` for camera_info: ``(arrived, calibration)``; the calibration is
        ``None`` when the camera_info says the camera is not calibrated (``k[0] == 0``).

        Raises
        ------
        InputError
            The camera_info is not a usable calibration.
        """
        if self.info_topic is None:
            return False, None
        if not self._spin_until(lambda: self._info is not None, wait_s):
            return False, None
        with self._lock:
            info = self._info
        return True, camera_from_info(info)

    def close(self) -> None:
        """Destroy the node."""
        try:
            self._executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        except Exception:
            pass


def _stamp(msg: Any) -> float:
    """A message's header stamp, seconds."""
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _lost_events(callback: Callable[[Any], None]) -> Any:
    """Subscription event callbacks with ``message_lost`` (rclpy's, of any release)."""
    try:
        from rclpy.event_handler import SubscriptionEventCallbacks
    except ImportError:  # before Iron
        from rclpy.qos_event import SubscriptionEventCallbacks
    return SubscriptionEventCallbacks(message_lost=callback)


def open_ros2_camera(
    calibration: Path | None, camera_spec: str, options: Ros2Options | None = None
) -> tuple[Ros2ImageSource, Camera]:
    """Open a ROS 2 camera once: its image source (subscribed to the camera_info too) and the
    run's calibration (:func:`choose_calibration`).

    The camera_info is waited for ``options.wait_s`` without a file, :data:`COMPARE_WAIT_S`
    with one. The source is not spun until read: wrap it in
    :class:`~hbvs.sources.camera.LatestFrame` for a run. It is closed when the choice fails.

    Raises
    ------
    InputError
        Not a ROS 2 spec; a file that cannot be read; no usable camera_info and no file.
    """
    if not is_ros2_spec(camera_spec):
        raise InputError(f"--camera {camera_spec!r} is not a ROS 2 camera (ros2[:TOPIC])")
    options = options or Ros2Options()
    given = load_camera(calibration) if calibration is not None else None
    wait = COMPARE_WAIT_S if given is not None else options.wait_s
    info_topic = options.info_topic(camera_spec)
    source = Ros2ImageSource(options.image_topic(camera_spec), info_topic)
    try:
        try:
            found, info = source.camera(wait)
        except InputError as exc:  # it arrived, but is no usable calibration
            found, info = True, exc
        camera = choose_calibration(given, calibration, found, info, info_topic, LIVE_REMEDY, wait)
    except BaseException:
        source.close()
        raise
    return source, camera


def run_camera(
    calibration: Path | None, camera_spec: str, options: Ros2Options | None = None
) -> Camera:
    """The calibration a run uses: the file, or (a ROS 2 camera) the one
    :func:`open_ros2_camera` chooses, its source closed again.

    Parameters
    ----------
    calibration : pathlib.Path or None
        The ``--calibration`` file, if given.
    camera_spec : str
        The ``--camera`` spec; ``ros2[:TOPIC]`` can supply the calibration itself.
    options : Ros2Options, optional
        Preset, namespace, camera_info topic and wait of a ROS 2 camera.

    Raises
    ------
    InputError
        No file and not a ROS 2 camera; or no calibrated camera_info within the wait.
    """
    if not is_ros2_spec(camera_spec):
        if calibration is None:
            raise InputError(
                "--calibration is needed: only a ROS 2 camera (--camera ros2[:TOPIC]) brings its "
                "own calibration (camera_info)"
            )
        return load_camera(calibration)
    source, camera = open_ros2_camera(calibration, camera_spec, options)
    source.close()
    return camera
