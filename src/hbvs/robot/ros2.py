"""ROS 2 adapter: velocity commands on ``cmd_vel``; the ``rclpy`` start and the quality of
service that :class:`hbvs.sources.ros2.Ros2ImageSource` (images and ``camera_info``) uses too.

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
import time
import warnings
from typing import Any

from hbvs.core.errors import HbvsWarning, RobotError
from hbvs.core.geometry import Pose
from hbvs.core.lifetime import Stopping
from hbvs.robot.diffdrive import DiffDrive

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


def topic_publishers(
    node: Any, topic: str, wait_s: float, ignore: tuple[str, ...] = ()
) -> list[Any]:
    """The topic's publishers (those of nodes named in ``ignore`` left out), the first seen
    within ``wait_s``; empty when none is seen.
    """
    end = time.monotonic() + wait_s
    while True:
        pubs = [p for p in node.get_publishers_info_by_topic(topic) if p.node_name not in ignore]
        if pubs or time.monotonic() >= end:
            return pubs
        time.sleep(0.05)


def all_reliable(publishers: list[Any]) -> bool:
    """Whether there are publishers and all publish reliable."""
    from rclpy.qos import ReliabilityPolicy

    return bool(publishers) and all(
        p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers
    )


def publishers_all_reliable(node: Any, topic: str, wait_s: float) -> bool:
    """Whether the topic's publishers (the first seen within ``wait_s``) are all reliable;
    ``False`` when none is seen.
    """
    return all_reliable(topic_publishers(node, topic, wait_s))


class Ros2Drive(Stopping):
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
        How long to look for the topic's subscribers, seconds; none seen gives one
        :class:`~hbvs.core.errors.HbvsWarning`.
    """

    def __init__(
        self,
        topic: str = "/cmd_vel",
        robot: DiffDrive | None = None,
        stamped: bool | None = None,
        discover_s: float = 5.0,
    ) -> None:
        rclpy = _rclpy()
        from geometry_msgs.msg import Twist, TwistStamped

        self.topic = topic
        self.robot = robot or DiffDrive()
        self.node = rclpy.create_node("hbvs_drive")
        if stamped is None:
            stamped = self._subscribers_take_stamped(discover_s)
        self.stamped = stamped
        self._type = TwistStamped if stamped else Twist
        self.pub = self.node.create_publisher(self._type, topic, _qos(True, 10))
        self.published = 0

    def _subscribers_take_stamped(self, wait_s: float) -> bool:
        end = time.monotonic() + wait_s
        while True:
            subs = self.node.get_subscriptions_info_by_topic(self.topic)
            if subs:
                return any(s.topic_type == TWIST_STAMPED for s in subs)
            if time.monotonic() >= end:
                warnings.warn(
                    f"nothing subscribes to {self.topic} yet (is the robot's driver running, "
                    "with this namespace?): publishing geometry_msgs/Twist",
                    HbvsWarning,
                    stacklevel=3,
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

    def apply(self, v: float, w: float, dt: float) -> tuple[float, float]:
        """Publish one command (``dt`` is the loop's; the robot holds it until the next);
        returns the velocity published, m/s and rad/s.
        """
        try:
            self.pub.publish(self._message(v, w))
        except Exception as exc:  # the context is gone, the middleware failed
            raise RobotError(f"cannot publish on {self.topic}: {exc}") from None
        self.published += 1
        return float(v), float(w)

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
