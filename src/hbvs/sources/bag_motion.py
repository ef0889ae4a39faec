"""How the robot moved, from a ROS 2 bag: its odometry topic, or else the commands it was sent.

A route taught from a recording (``hbvs teach --from BAG``) needs the motion between its frames.
A bag gives it two ways, the first that the bag holds:

- an odometry topic (``nav_msgs/Odometry``; the robot driver's wheel odometry): the pose of
  ``base_link`` in the ``odom`` frame (ROS's axes, REP 103: ``x`` forward, ``y`` left, yaw
  counter-clockwise about ``z``);
- a command topic (``geometry_msgs/Twist`` or ``TwistStamped``): what the robot was told, held
  until the next (as a driver holds it; for at most ``hold_s``), ``linear.x`` in m/s and
  ``angular.z`` in rad/s. A robot that did not carry a command out moves otherwise than this
  says: an odometry topic is the better of the two.

Times are header stamps (log times where a stamp is zero), nanoseconds, the clock of the image
stamps (:class:`~hbvs.sources.bag.BagSource`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.core.errors import InputError
from hbvs.core.geometry import quaternion_yaw
from hbvs.sources import bag_msgs as msgs

ODOMETRY = "nav_msgs/msg/Odometry"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
COMMAND_TYPES = (msgs.TWIST, TWIST_STAMPED)


@dataclass(frozen=True)
class BagMotion:
    """The motion a bag records: odometry poses, or commands.

    Attributes
    ----------
    kind : {"odometry", "commands"}
        Which the bag gave.
    topic : str
        The topic it came from.
    t_ns : numpy.ndarray
        Message times, nanoseconds, in time order.
    values : numpy.ndarray
        ``(N, 3)``: odometry ``x, y, yaw`` (m, m, rad; ROS axes), or commands ``v, w, 0``
        (m/s, rad/s).
    """

    kind: str
    topic: str
    t_ns: np.ndarray
    values: np.ndarray


def _choose(reader: Any, types: tuple[str, ...], topic: str | None, what: str) -> Any | None:
    found = [c for c in reader.connections if c.msgtype in types]
    if topic is not None:
        named = [c for c in reader.connections if c.topic == topic]
        if not named:
            listed = ", ".join(sorted({c.topic for c in found})) or "none"
            raise InputError(f"the bag has no topic {topic}; its {what} topics: {listed}")
        usable = [c for c in named if c.msgtype in types]
        if not usable:
            raise InputError(
                f"the topic {topic} carries {named[0].msgtype}, not {' or '.join(types)}"
            )
        return usable[0]
    topics = sorted({c.topic for c in found})
    if len(topics) > 1:
        raise InputError(
            f"the bag has {len(topics)} {what} topics ({', '.join(topics)}): name one with "
            f"--{'odom' if what == 'odometry' else 'cmd'}-topic TOPIC"
        )
    return found[0] if found else None


def read_motion(
    path: Path, odom_topic: str | None = None, cmd_topic: str | None = None
) -> BagMotion:
    """The bag's odometry (``odom_topic``, or its only ``nav_msgs/Odometry`` topic), or else its
    commands (``cmd_topic``, or its only ``Twist`` or ``TwistStamped`` topic).

    Raises
    ------
    InputError
        The bag does not open, a named topic is missing or of another type, several topics
        could be meant, or the bag holds neither odometry nor commands.
    """
    from rosbags.highlevel import AnyReader

    msgs.require_rosbags("reading a ROS 2 bag")
    try:
        reader = AnyReader([Path(path)], default_typestore=msgs.typestore())
        reader.open()
    except Exception as exc:
        raise InputError(f"cannot read the ROS 2 bag {path}: {msgs.one_line(exc)}") from None
    try:
        odom = (
            None if cmd_topic is not None else _choose(reader, (ODOMETRY,), odom_topic, "odometry")
        )
        conn = odom or _choose(reader, COMMAND_TYPES, cmd_topic, "command")
        if conn is None:
            raise InputError(
                f"the bag {path} records no odometry (nav_msgs/Odometry) and no commands "
                "(geometry_msgs/Twist): record the robot's odometry topic with its images"
            )
        times, values = [], []
        for c, log_ns, raw in reader.messages(connections=[conn]):
            try:
                msg = reader.deserialize(raw, c.msgtype)
            except Exception as exc:
                raise InputError(
                    f"a message on {c.topic} in {path} does not deserialize: {msgs.one_line(exc)}"
                ) from None
            times.append(msgs.stamp_ns(msg) or log_ns)
            if conn is odom:
                pose = msg.pose.pose
                q = pose.orientation
                yaw = quaternion_yaw(q.w, q.x, q.y, q.z)
                values.append((pose.position.x, pose.position.y, yaw))
            else:
                twist = msg.twist if c.msgtype == TWIST_STAMPED else msg
                values.append((twist.linear.x, twist.angular.z, 0.0))
    finally:
        reader.close()
    if not times:
        raise InputError(f"the topic {conn.topic} in {path} holds no messages")
    t = np.array(times, dtype=np.int64)
    v = np.array(values, dtype=float)
    if not np.all(np.isfinite(v)):
        raise InputError(f"the topic {conn.topic} in {path} holds values that are not finite")
    order = np.argsort(t, kind="stable")
    return BagMotion("odometry" if conn is odom else "commands", conn.topic, t[order], v[order])
