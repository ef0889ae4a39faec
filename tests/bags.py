"""ROS 2 bags for the tests, written with rosbags' own writer (MCAP or sqlite3)."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from hbvs.core.camera import Camera
from hbvs.record.bag import info_message
from hbvs.robot.ros2_convert import array_to_image_fields
from hbvs.sources import bag_msgs as msgs

CAMERA = Camera.from_fov(64, 48, 60.0)


def frames(n: int, colour: bool = False, seed: int = 0) -> list[np.ndarray]:
    """``n`` random 64x48 frames (grey, or BGR)."""
    rng = np.random.default_rng(seed)
    shape = (48, 64, 3) if colour else (48, 64)
    return [rng.integers(0, 256, shape, dtype=np.uint8) for _ in range(n)]


def image_msg(image: np.ndarray, ns: int, encoding: str) -> object:
    """A ``sensor_msgs/Image`` in ``encoding``."""
    f = array_to_image_fields(image, encoding)
    f["data"] = np.frombuffer(f["data"], np.uint8)
    return msgs.typestore().types[msgs.IMAGE](header=msgs.header(ns, "cam"), **f)


def compressed_msg(image: np.ndarray, ns: int, codec: str) -> object:
    """A ``sensor_msgs/CompressedImage`` (``jpeg`` or ``png``)."""
    ok, data = cv2.imencode(f".{'jpg' if codec == 'jpeg' else codec}", image)
    assert ok
    return msgs.typestore().types[msgs.COMPRESSED_IMAGE](
        header=msgs.header(ns, "cam"), format=codec, data=data.reshape(-1)
    )


def info_msg(camera: Camera = CAMERA, ns: int = 0) -> object:
    """A ``sensor_msgs/CameraInfo`` of ``camera``."""
    return info_message(camera, ns)


def write_bag(
    path: Path,
    messages: list[tuple[str, str, int, object]],
    storage: str = "mcap",
    empty: tuple[tuple[str, str], ...] = (),
) -> Path:
    """A rosbag2 folder holding ``(topic, msgtype, log time ns, message)`` in that order, and
    the topics ``empty`` (``(topic, msgtype)``) without messages.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    ts = msgs.typestore()
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        conns = {}
        for topic, msgtype in [(t, m) for t, m, _, _ in messages] + list(empty):
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=ts)
        for topic, msgtype, ns, msg in messages:
            data = msg if isinstance(msg, bytes) else ts.serialize_cdr(msg, msgtype)
            writer.write(conns[topic], ns, data)
    return path


def image_bag(path: Path, images, storage="mcap", kind="mono8", info=True) -> Path:
    """A bag of ``images`` on ``/cam/image_raw`` (``kind``: an encoding, ``jpeg`` or ``png``,
    the latter two on ``/cam/image_raw/compressed``), 10 Hz from t = 5 s, and (with ``info``)
    camera_info on ``/cam/camera_info``.
    """
    out = []
    for k, img in enumerate(images):
        ns = 5_000_000_000 + k * 100_000_000
        if kind in ("jpeg", "png"):
            out.append(
                (
                    "/cam/image_raw/compressed",
                    msgs.COMPRESSED_IMAGE,
                    ns,
                    compressed_msg(img, ns, kind),
                )
            )
        else:
            out.append(("/cam/image_raw", msgs.IMAGE, ns, image_msg(img, ns, kind)))
        if info:
            out.append(("/cam/camera_info", msgs.CAMERA_INFO, ns, info_msg(CAMERA, ns)))
    return write_bag(path, out, storage)


def read_bag(path: Path) -> dict[str, list[tuple[int, object]]]:
    """Every message of a bag, by topic: ``(log time ns, message)``, with rosbags' reader."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([Path(path)]) as reader:
        for conn, ns, raw in reader.messages(connections=reader.connections):
            out.setdefault(conn.topic, []).append((ns, reader.deserialize(raw, conn.msgtype)))
    return out


def bag_types(path: Path) -> dict[str, tuple[str, int]]:
    """``{topic: (msgtype, message count)}`` as rosbags' reader sees a bag."""
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(path)]) as reader:
        return {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}


def odometry_msg(ns: int, x: float, y: float, yaw: float) -> object:
    """A ``nav_msgs/Odometry`` at ``x, y`` (m), heading ``yaw`` (rad), ROS axes, no twist."""
    types = msgs.typestore().types
    point = types["geometry_msgs/msg/Point"](x=x, y=y, z=0.0)
    quat = types["geometry_msgs/msg/Quaternion"](
        x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
    )
    pose = types["geometry_msgs/msg/PoseWithCovariance"](
        pose=types["geometry_msgs/msg/Pose"](position=point, orientation=quat),
        covariance=np.zeros(36),
    )
    vec = types["geometry_msgs/msg/Vector3"]
    twist = types["geometry_msgs/msg/TwistWithCovariance"](
        twist=types["geometry_msgs/msg/Twist"](
            linear=vec(x=0.0, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)
        ),
        covariance=np.zeros(36),
    )
    return types["nav_msgs/msg/Odometry"](
        header=msgs.header(ns, "odom"), child_frame_id="base_link", pose=pose, twist=twist
    )


def twist_stamped_msg(ns: int, v: float, w: float) -> object:
    """A ``geometry_msgs/TwistStamped`` of ``v`` (m/s) and ``w`` (rad/s)."""
    types = msgs.typestore().types
    vec = types["geometry_msgs/msg/Vector3"]
    twist = types["geometry_msgs/msg/Twist"](
        linear=vec(x=v, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=w)
    )
    return types["geometry_msgs/msg/TwistStamped"](header=msgs.header(ns, "base_link"), twist=twist)
