"""ROS 2 adapter: velocity commands on ``cmd_vel``, images and ``camera_info`` from a camera.

``rclpy`` is imported only when the adapter is used; without a ROS 2 installation the adapter
says so plainly. Frames follow REP 103: ``linear.x`` forward (m/s), ``angular.z`` a left turn
(rad/s), which are the loop's ``v`` and ``w``.

Quality of service: images are read volatile, keeping the last two, best effort (the
sensor-data profile, which any publisher matches) unless every publisher of the topic is
reliable: then reliable, since best effort loses large frames on a loaded machine (on two busy
cores a best-effort reader got 42 of about 115 rgb8 640x480 frames, a reliable one every
frame). ``camera_info`` is read best effort; commands are published reliable, volatile, depth 10.

``rclpy`` is started without its signal handlers, so Ctrl-C and SIGTERM reach hbvs, which then
publishes the stop command before the node goes away.

The loop calls :meth:`Ros2Drive.apply` at every step, so commands are re-published at the loop
rate: a robot driver with a ``cmd_vel`` timeout stops the robot when hbvs dies or stalls.
"""

from __future__ import annotations

import atexit
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.errors import InputError, RobotError
from hbvs.core.geometry import Pose
from hbvs.robot.diffdrive import DiffDrive
from hbvs.robot.ros2_convert import camera_from_info, compressed_to_array, image_to_array
from hbvs.robot.ros2_topics import is_compressed

#: The message type a ``TwistStamped`` subscriber advertises in the ROS graph.
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"


def _rclpy() -> Any:
    """``rclpy``, started once for this process (without its signal handlers)."""
    try:
        import rclpy
        from rclpy.signals import SignalHandlerOptions
    except ImportError:
        raise RobotError(
            "ROS 2 is not available here: rclpy is not installed. Source your ROS 2 environment "
            "(e.g. 'source /opt/ros/jazzy/setup.bash') in this shell, then run hbvs again"
        ) from None
    if not rclpy.ok():
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        atexit.register(rclpy.try_shutdown)
    return rclpy


def _qos(reliable: bool, depth: int) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )


def publishers_all_reliable(node: Any, topic: str, wait_s: float) -> bool:
    """Whether the topic's publishers (the first seen within ``wait_s``) are all reliable;
    ``False`` when none is seen.
    """
    from rclpy.qos import ReliabilityPolicy

    end = time.monotonic() + wait_s
    while True:
        pubs = node.get_publishers_info_by_topic(topic)
        if pubs:
            return all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in pubs)
        if time.monotonic() >= end:
            return False
        time.sleep(0.05)


def _warn(message: str) -> None:
    print(f"warning: {message}", file=sys.stderr)


class Ros2Drive:
    """Publishes the loop's commands as ``Twist`` (or ``TwistStamped``) messages.

    Parameters
    ----------
    topic : str
        Command topic, e.g. ``/cmd_vel``.
    robot : DiffDrive
        Wheel limit applied before publishing (the robot's own limits still apply).
    stamped : bool, optional
        Publish ``TwistStamped``; ``None`` (default): whatever the topic's subscribers take
        (``webots_ros2`` on Jazzy and later takes ``TwistStamped``), ``Twist`` when none is
        seen within ``discover_s``.
    discover_s : float
        How long to look for the topic's subscribers, seconds.
    warn : callable
        Takes the one-line warning when no subscriber is seen.
    """

    def __init__(
        self,
        topic: str = "/cmd_vel",
        robot: DiffDrive | None = None,
        stamped: bool | None = None,
        discover_s: float = 5.0,
        warn: Callable[[str], None] = _warn,
    ) -> None:
        rclpy = _rclpy()
        from geometry_msgs.msg import Twist, TwistStamped

        self.topic = topic
        self.robot = robot or DiffDrive()
        self.node = rclpy.create_node("hbvs_drive")
        if stamped is None:
            stamped = self._subscribers_take_stamped(discover_s, warn)
        self.stamped = stamped
        self._type = TwistStamped if stamped else Twist
        self.pub = self.node.create_publisher(self._type, topic, _qos(True, 10))
        self.published = 0

    def _subscribers_take_stamped(self, wait_s: float, warn: Callable[[str], None]) -> bool:
        end = time.monotonic() + wait_s
        while True:
            subs = self.node.get_subscriptions_info_by_topic(self.topic)
            if subs:
                return any(s.topic_type == TWIST_STAMPED for s in subs)
            if time.monotonic() >= end:
                warn(
                    f"nothing subscribes to {self.topic} yet (is the robot's driver running, "
                    "with this namespace?): publishing geometry_msgs/Twist"
                )
                return False
            time.sleep(0.05)

    def limit(self, v: float, w: float) -> tuple[float, float]:
        """The command the wheels can carry out."""
        return self.robot.limit(v, w)

    def _message(self, v: float, w: float) -> Any:
        msg = self._type()
        twist = msg.twist if self.stamped else msg
        if self.stamped:
            msg.header.stamp = self.node.get_clock().now().to_msg()
            msg.header.frame_id = "base_link"
        twist.linear.x = float(v)
        twist.angular.z = float(w)
        return msg

    def apply(self, v: float, w: float, dt: float) -> None:
        """Publish one command (``dt`` is the loop's; the robot holds it until the next)."""
        try:
            self.pub.publish(self._message(v, w))
        except Exception as exc:  # the context is gone, the middleware failed
            raise RobotError(f"cannot publish on {self.topic}: {exc}") from None
        self.published += 1

    def stop(self) -> None:
        """Publish a zero command and wait (briefly) until reliable subscribers have it.

        Never raises: it runs on every way a run ends, failures included.
        """
        try:
            self.pub.publish(self._message(0.0, 0.0))
            self.published += 1
            from rclpy.duration import Duration

            self.pub.wait_for_all_acked(Duration(seconds=0.5))
        except Exception:
            pass

    def truth(self) -> Pose | None:
        """No ground truth."""
        return None

    def close(self) -> None:
        """Stop the robot, then destroy the node."""
        self.stop()
        try:
            self.node.destroy_node()
        except Exception:
            pass


class Ros2ImageSource:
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
        kind = CompressedImage if self.compressed else Image
        self.reliable = publishers_all_reliable(self.node, topic, discover_s)
        self.node.create_subscription(kind, topic, self._on_image, _qos(self.reliable, 2))
        if info_topic:
            self.node.create_subscription(CameraInfo, info_topic, self._on_info, _qos(False, 2))

    def _on_image(self, msg: Any) -> None:
        with self._lock:
            self._msg = msg
            self._fresh = True

    def _on_info(self, msg: Any) -> None:
        with self._lock:
            self._info = msg

    def _spin_until(self, ready: Callable[[], bool], seconds: float) -> bool:
        end = time.monotonic() + seconds
        while not ready():
            if time.monotonic() >= end:
                return False
            self._executor.spin_once(timeout_sec=0.05)
        return True

    def read(self) -> tuple[float, np.ndarray]:
        """The next image (its header stamp in seconds, the image); :class:`InputError` when
        none arrives within ``timeout`` or it cannot be decoded.
        """
        if not self._spin_until(lambda: self._fresh, self.timeout):
            kind = "CompressedImage" if self.compressed else "Image"
            raise InputError(
                f"no image on the ROS 2 topic {self.topic} ({kind}) within {self.timeout:g} s: "
                "check the topic name and namespace ('ros2 topic list -t')"
            )
        with self._lock:
            msg, self._fresh = self._msg, False
        image = compressed_to_array(msg) if self.compressed else image_to_array(msg)
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        return stamp, image

    def camera(self, wait_s: float) -> tuple[bool, Camera | None]:
        """Wait up to ``wait_s`` for camera_info: ``(arrived, calibration)``; the calibration is
        ``None`` when the camera_info says the camera is not calibrated (``k[0] == 0``).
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
