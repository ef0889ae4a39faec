"""Hearing a ROS 2 robot driven by someone else: its command topic or its odometry, live.

``hbvs teach --robot ros2 --camera ros2 --listen`` teaches while a teleop
(``teleop_twist_keyboard``, a joystick, a planner) drives the robot: hbvs publishes nothing while
it teaches and hears, on the robot's command topic, ``geometry_msgs/Twist`` or ``TwistStamped``
(whichever the topic's publishers send; ``Twist`` when none is seen), or with
``--listen-odom TOPIC`` the robot driver's ``nav_msgs/Odometry`` (the better of the two: what
the wheels did, not what they were told).
Messages go to a sink (a :class:`~hbvs.route.heard.HeardMotion`) stamped with ``time.monotonic()``
on arrival, from a spinning thread of the listener's own node. Commands are read reliable, depth
10, when every publisher seen is reliable (a best-effort publisher matches only a best-effort
reader, which is what is asked for otherwise); odometry best effort.
"""

from __future__ import annotations

import threading
import time
import warnings
from typing import Any, Protocol

from hbvs.core.errors import HbvsWarning
from hbvs.core.geometry import quaternion_yaw
from hbvs.robot.ros2 import TWIST_STAMPED, _qos, _rclpy, all_reliable, topic_publishers

#: This process's node that publishes the stop at the end: its publisher is not the teleop.
OWN_NODES = ("hbvs_drive",)


class MotionSink(Protocol):
    """Where heard motion goes (:class:`~hbvs.route.heard.HeardMotion`)."""

    kind: str

    def command(self, t: float, v: float, w: float) -> None:
        """A command heard at ``t`` (s): ``v`` (m/s), ``w`` (rad/s)."""
        ...

    def odometry(self, t: float, x: float, y: float, yaw: float, v: float, w: float) -> None:
        """An odometry pose (ROS axes, m and rad) and twist heard at ``t`` (s)."""
        ...


class Ros2MotionListener:
    """Subscribes to a command or odometry topic and feeds what it hears to ``motion``.

    Parameters
    ----------
    topic : str
        The absolute topic.
    motion : MotionSink
        Takes what is heard; its ``kind`` (``"commands"`` or ``"odometry"``) says what the
        topic carries.
    discover_s : float
        How long to look for the topic's publishers (their message type, their reliability),
        seconds; none seen gives one :class:`~hbvs.core.errors.HbvsWarning`.
    """

    def __init__(self, topic: str, motion: MotionSink, discover_s: float = 5.0) -> None:
        rclpy = _rclpy()
        from rclpy.executors import SingleThreadedExecutor

        self.topic = topic
        self.motion = motion
        kind = motion.kind
        self.node = rclpy.create_node("hbvs_listen")
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(self.node)
        publishers = topic_publishers(self.node, topic, discover_s, OWN_NODES)
        if not publishers:
            who = "robot's driver" if kind == "odometry" else "teleop"
            warnings.warn(
                f"nothing publishes on {topic} yet (is the {who} running, with this "
                "namespace?): listening all the same",
                HbvsWarning,
                stacklevel=2,
            )
        if kind == "odometry":
            from nav_msgs.msg import Odometry

            self.node.create_subscription(Odometry, topic, self._on_odometry, _qos(False, 10))
        else:
            from geometry_msgs.msg import Twist, TwistStamped

            self._stamped = any(p.topic_type == TWIST_STAMPED for p in publishers)
            kind_type = TwistStamped if self._stamped else Twist
            qos = _qos(all_reliable(publishers), 10)
            self.node.create_subscription(kind_type, topic, self._on_command, qos)
        self._running = True
        self._thread = threading.Thread(target=self._spin, name="listen", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self._running:
            try:
                self._executor.spin_once(timeout_sec=0.05)
            except Exception:  # the context is shutting down
                return

    def _on_command(self, msg: Any) -> None:
        twist = msg.twist if self._stamped else msg
        self.motion.command(time.monotonic(), float(twist.linear.x), float(twist.angular.z))

    def _on_odometry(self, msg: Any) -> None:
        p, t = msg.pose.pose, msg.twist.twist
        q = p.orientation
        self.motion.odometry(
            time.monotonic(),
            float(p.position.x),
            float(p.position.y),
            quaternion_yaw(q.w, q.x, q.y, q.z),
            float(t.linear.x),
            float(t.angular.z),
        )

    def close(self) -> None:
        """Stop hearing and destroy the node."""
        self._running = False
        self._thread.join(timeout=1.0)
        try:
            self._executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        except Exception:
            pass
