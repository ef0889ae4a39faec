"""What the ROS 2 bag writer and reader share: the optional ``rosbags`` package, its message
types, ROS times, and the pose convention of the poses hbvs writes.

``rosbags`` (pure Python, no ROS installation) is the optional extra ``hbvs[bags]``; it is
imported only when a bag is read or written, and its absence is one line naming the extra.

Poses are written as ``geometry_msgs/PoseStamped`` in the target frame (the camera frame at the
target pose; optical axes: x right, y down, z forward). A planar pose ``(x, z, phi)`` (metres,
metres, radians; ``phi > 0`` a left turn, counter-clockwise seen from above) is the position
``(x, 0, z)`` and the orientation of the current camera's axes in the target frame: a rotation
by ``-phi`` about the target's y axis (y points down, so a left turn is negative about it), the
quaternion ``(x, y, z, w) = (0, -sin(phi / 2), 0, cos(phi / 2))``.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

from hbvs.core.errors import ConfigError

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
TWIST = "geometry_msgs/msg/Twist"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
#: Image message types a replay reads.
IMAGE_TYPES = (IMAGE, COMPRESSED_IMAGE)
#: Suffixes of a bag's storage files (MCAP, sqlite3): a bag may be given as one of them, and a
#: name ending so is a storage file, not a bag's folder.
STORAGE_SUFFIXES = (".mcap", ".db3")


def one_line(exc: BaseException, most: int = 300) -> str:
    """An exception's text on one line (rosbags' messages may span several), at most ``most``
    characters.
    """
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= most else text[: most - 3] + "..."


def require_rosbags(what: str) -> None:
    """Refuse, with one line naming the extra, when ``rosbags`` is not installed.

    Raises
    ------
    ConfigError
        ``rosbags`` cannot be imported.
    """
    try:
        import rosbags.highlevel
        import rosbags.rosbag2  # noqa: F401
    except ImportError:
        raise ConfigError(f"{what} needs the rosbags package: pip install 'hbvs[bags]'") from None


@cache
def typestore() -> Any:
    """The ROS 2 Humble message definitions (Image, CameraInfo, Twist and PoseStamped are the
    same in every ROS 2 release since).
    """
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def ros_time(ns: int) -> Any:
    """A ``builtin_interfaces/Time`` of ``ns`` nanoseconds (since the epoch, or the run's start)."""
    cls = typestore().types["builtin_interfaces/msg/Time"]
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return cls(sec=sec, nanosec=nanosec)


def header(ns: int, frame_id: str) -> Any:
    """A ``std_msgs/Header`` stamped ``ns`` nanoseconds in ``frame_id``."""
    return typestore().types["std_msgs/msg/Header"](stamp=ros_time(ns), frame_id=frame_id)


def stamp_ns(msg: Any) -> int:
    """A message's header stamp in nanoseconds (0 when it has none)."""
    stamp = getattr(getattr(msg, "header", None), "stamp", None)
    if stamp is None:
        return 0
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def heading_quaternion(phi: float) -> tuple[float, float, float, float]:
    """The orientation ``(x, y, z, w)`` of a camera at heading ``phi`` (radians) in the target
    frame: a rotation by ``-phi`` about the target's y axis (see the module's notes).
    """
    return 0.0, -math.sin(phi / 2.0), 0.0, math.cos(phi / 2.0)


def quaternion_heading(x: float, y: float, z: float, w: float) -> float:
    """The heading ``phi`` (radians, in ``(-pi, pi]``) of an orientation written by
    :func:`heading_quaternion` (the rotation about the y axis; other components are ignored).
    """
    return -2.0 * math.atan2(y, w) if w >= 0 else -2.0 * math.atan2(-y, -w)
