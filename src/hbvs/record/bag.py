"""Runs recorded as ROS 2 bags: an observer that writes each step to a rosbag2 folder in MCAP.

The bag (``--bag DIR`` on ``hbvs simulate`` and ``hbvs run``) is a new folder holding
``metadata.yaml`` and ``DIR.mcap`` (zstd-compressed chunks), readable by ``ros2 bag``,
Foxglove, ``rosbags`` and ``hbvs replay``. Its topics, one message of each a step:

- ``/camera/image_raw`` (``sensor_msgs/Image``, frame ``camera_optical_frame``): the camera
  image as the front end saw it, ``mono8`` (grey) or ``bgr8`` (colour; ``bgra8`` with alpha).
  Only steps with a new image have one (the points and model fidelities have no images, and a
  simulated dropped frame has none), so the topic is absent from an image-less run.
- ``/camera/camera_info`` (``sensor_msgs/CameraInfo``): the run's calibration (``plumb_bob``, or
  ``rational_polynomial`` for 8 coefficients), with the step's stamp.
- ``/cmd_vel`` (``geometry_msgs/Twist``): what was sent to the wheels, ``linear.x`` in m/s and
  ``angular.z`` in rad/s (the log's ``v_cmd``, ``w_cmd``: zero unless the controller was running).
- ``/hbvs/estimated_pose`` (``geometry_msgs/PoseStamped``, frame ``target_optical_frame``): the
  pose the front end measured, up to scale, in metres through the controller's wall-distance
  estimate (``controller.wall_distance_estimate_m``); only steps with a pose estimate.
- ``/hbvs/true_pose`` (same type and frame; simulation only): the true pose.

A route run (``hbvs teach``, ``hbvs repeat``) names its own frame
(:class:`~hbvs.runtime.step.MapFrame`, ``route_optical_frame``: optical axes at the taught
start): both poses are written in it, the estimate being the one the follower (or, teaching,
the odometry) keeps.

Poses follow :mod:`hbvs.sources.bag_msgs` (position ``(x, 0, z)``, a rotation by ``-phi`` about
the target's y axis). Stamps (header stamps and bag times alike): the step's time ``t`` from 0
in a simulation (simulated time), the wall clock at the start plus ``t`` on a robot.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.errors import ConfigError, InputError
from hbvs.core.geometry import Pose
from hbvs.record.outputs import output_folder
from hbvs.robot.ros2_convert import info_fields
from hbvs.runtime.step import MapFrame, RunInfo, Step
from hbvs.sources import bag_msgs as msgs

IMAGE_TOPIC = "/camera/image_raw"
INFO_TOPIC = "/camera/camera_info"
CMD_VEL_TOPIC = "/cmd_vel"
ESTIMATED_POSE_TOPIC = "/hbvs/estimated_pose"
TRUE_POSE_TOPIC = "/hbvs/true_pose"
#: The frame of the images and the camera_info (optical: x right, y down, z forward).
CAMERA_FRAME = "camera_optical_frame"
#: The frame of the poses: the camera frame at the target pose (optical axes).
TARGET_FRAME = "target_optical_frame"
#: Image encodings by channel count.
ENCODING_BY_CHANNELS = {1: "mono8", 3: "bgr8", 4: "bgra8"}


def check_bag_output(
    path: Path | str | None,
    *,
    inputs: Iterable[Path | str | None] = (),
    folders: Iterable[Path | str | None] = (),
) -> Path:
    """Check ``--bag`` before any work: rosbags is installed, and the path is a new (or empty)
    folder that is no input and not named like a storage file (collisions with the command's
    other outputs are :class:`~hbvs.record.plan.OutputPlan`'s to check).

    ``--overwrite`` does not apply to bags: an existing bag is never replaced (remove it first).

    Raises
    ------
    ConfigError
        rosbags missing, or the path is unusable.
    """
    msgs.require_rosbags("--bag")
    bag = output_folder(path, "--bag", inputs=inputs, folders=folders)
    if bag.suffix.lower() in msgs.STORAGE_SUFFIXES:
        raise ConfigError(
            f"--bag {bag}: a ROS 2 bag is a folder (it will hold metadata.yaml and "
            f"{bag.stem}.mcap): give the folder's name, e.g. {bag.with_suffix('')}"
        )
    return bag


def image_message(image: np.ndarray, ns: int) -> Any:
    """A ``sensor_msgs/Image`` of an 8-bit grey, BGR or BGRA array, as it is."""
    pixels = np.ascontiguousarray(image, dtype=np.uint8)
    channels = 1 if pixels.ndim == 2 else pixels.shape[2]
    height, width = pixels.shape[:2]
    return msgs.typestore().types[msgs.IMAGE](
        header=msgs.header(ns, CAMERA_FRAME),
        height=height,
        width=width,
        encoding=ENCODING_BY_CHANNELS[channels],
        is_bigendian=0,
        step=width * channels,
        data=pixels.reshape(-1),
    )


def info_message(camera: Camera, ns: int) -> Any:
    """A ``sensor_msgs/CameraInfo`` of a calibration (full frame, no binning)."""
    types = msgs.typestore().types
    fields = info_fields(camera)
    roi = types["sensor_msgs/msg/RegionOfInterest"](
        x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
    )
    return types[msgs.CAMERA_INFO](
        header=msgs.header(ns, CAMERA_FRAME),
        height=fields["height"],
        width=fields["width"],
        distortion_model=fields["distortion_model"],
        d=np.asarray(fields["d"], dtype=np.float64),
        k=np.asarray(fields["k"], dtype=np.float64),
        r=np.asarray(fields["r"], dtype=np.float64),
        p=np.asarray(fields["p"], dtype=np.float64),
        binning_x=0,
        binning_y=0,
        roi=roi,
    )


def twist_message(v: float, w: float) -> Any:
    """A ``geometry_msgs/Twist`` (non-finite values, never sent, are written as 0)."""
    types = msgs.typestore().types
    vector = types["geometry_msgs/msg/Vector3"]
    v = v if math.isfinite(v) else 0.0
    w = w if math.isfinite(w) else 0.0
    return types[msgs.TWIST](linear=vector(x=v, y=0.0, z=0.0), angular=vector(x=0.0, y=0.0, z=w))


def pose_message(pose: Pose, ns: int, frame: str = TARGET_FRAME) -> Any:
    """A ``geometry_msgs/PoseStamped`` of a planar pose in ``frame`` (optical axes)."""
    types = msgs.typestore().types
    qx, qy, qz, qw = msgs.heading_quaternion(pose.phi)
    body = types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=pose.x, y=0.0, z=pose.z),
        orientation=types["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
    )
    return types[msgs.POSE_STAMPED](header=msgs.header(ns, frame), pose=body)


class BagWriter:
    """An observer (:mod:`hbvs.runtime.step`) that writes a run as a ROS 2 bag (MCAP).

    Parameters
    ----------
    path : pathlib.Path
        The bag's folder: new, or an empty folder (checked by :func:`check_bag_output`).

    Attributes
    ----------
    counts : dict
        Messages written, by topic.
    """

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self.counts: dict[str, int] = {}
        self._writer: Any = None
        self._connections: dict[str, Any] = {}
        self._camera: Camera | None = None
        self._offset_ns = 0
        self._d_hat = 1.0
        self._frame: MapFrame | None = None

    def _fail(self, exc: BaseException) -> InputError:
        detail = getattr(exc, "strerror", None) or msgs.one_line(exc)
        return InputError(f"cannot write the ROS 2 bag {self.path}: {detail}")

    def start(self, run: RunInfo) -> None:
        """Create the bag and its topics."""
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        from hbvs import __version__

        self._camera = run.camera
        self._frame = run.frame
        self._d_hat = run.config.controller.wall_distance_estimate_m
        self._offset_ns = 0 if run.simulated else time.time_ns()
        if self.path.is_dir() and not any(self.path.iterdir()):
            self.path.rmdir()  # an empty folder was accepted: the writer makes its own
        try:
            writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            writer.set_custom_data("hbvs_version", __version__)
            writer.set_custom_data("hbvs_simulated", str(run.simulated).lower())
            writer.set_custom_data("hbvs_rate_hz", f"{run.config.loop.rate_hz:g}")
            writer.open()
        except Exception as exc:  # rosbags' WriterError, an OSError
            raise self._fail(exc) from None
        self._writer = writer
        topics = [(INFO_TOPIC, msgs.CAMERA_INFO), (CMD_VEL_TOPIC, msgs.TWIST)]
        topics.append((ESTIMATED_POSE_TOPIC, msgs.POSE_STAMPED))
        if run.simulated:
            topics.append((TRUE_POSE_TOPIC, msgs.POSE_STAMPED))
        for topic, msgtype in topics:
            self._connection(topic, msgtype)

    def _connection(self, topic: str, msgtype: str) -> Any:
        if topic not in self._connections:
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=msgs.typestore()
            )
            self.counts[topic] = 0
        return self._connections[topic]

    def _write(self, topic: str, msgtype: str, message: Any, ns: int) -> None:
        data = msgs.typestore().serialize_cdr(message, msgtype)
        try:
            self._writer.write(self._connection(topic, msgtype), ns, data)
        except OSError as exc:
            raise self._fail(exc) from None
        self.counts[topic] += 1

    def step(self, step: Step) -> None:
        """Write the step's messages: its image (where the step has one), the
        camera_info, the command sent (``/cmd_vel``), the estimated and (simulation) true poses.
        """
        if self._writer is None:
            return
        ns = self._offset_ns + max(0, round(step.t * 1e9))
        if step.image is not None:
            self._write(IMAGE_TOPIC, msgs.IMAGE, image_message(step.image, ns), ns)
        assert self._camera is not None
        self._write(INFO_TOPIC, msgs.CAMERA_INFO, info_message(self._camera, ns), ns)
        self._write(CMD_VEL_TOPIC, msgs.TWIST, twist_message(*step.sent), ns)
        frame, estimate, truth = TARGET_FRAME, None, step.truth
        if self._frame is not None:  # a route run: the controller's pose in the route's frame
            frame, estimate = self._frame.name, self._frame.estimate(step)
            truth = None if truth is None else self._frame.truth(truth)
        else:
            scaled = step.measurement.pose_scaled
            if step.measurement.valid and scaled is not None:
                estimate = scaled.in_metres(self._d_hat)
        if estimate is not None:
            message = pose_message(estimate, ns, frame)
            self._write(ESTIMATED_POSE_TOPIC, msgs.POSE_STAMPED, message, ns)
        if truth is not None:
            self._write(TRUE_POSE_TOPIC, msgs.POSE_STAMPED, pose_message(truth, ns, frame), ns)

    def close(self) -> None:
        """Finish the bag (its index and metadata.yaml); a second close does nothing."""
        writer, self._writer = self._writer, None
        if writer is None:
            return
        try:
            writer.close()
        except Exception as exc:  # the disk filled up, the folder went away
            with contextlib.suppress(Exception):
                writer.abort()
            raise self._fail(exc) from None
