"""Recorded ROS 2 bags as an image source: ``hbvs replay BAG --image-topic TOPIC``.

A bag is a rosbag2 folder (``metadata.yaml`` beside MCAP or sqlite3 storage) or one ``.mcap``
or ``.db3`` file, read with ``rosbags`` (``hbvs[bags]``). The image topic carries
``sensor_msgs/Image`` (any encoding :mod:`hbvs.robot.ros2_convert` reads) or
``sensor_msgs/CompressedImage`` (JPEG, PNG).

Frames come in the bag's own order (by log time, the time the recorder received them), one per
:meth:`BagSource.read`, streamed: the bag is never read into memory. A frame's time is its
header stamp (its log time when the stamp is zero), in seconds from the first frame's; the
replay loop takes one frame a step, as with a folder of frames. The calibration can come from
the bag's ``camera_info`` (its first message), see :func:`bag_camera`.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.camera_files import load_camera
from hbvs.core.errors import InputError, SourceEnded
from hbvs.core.lifetime import Closing
from hbvs.robot.ros2_convert import camera_from_info, compressed_to_array, image_to_array
from hbvs.robot.ros2_topics import info_beside
from hbvs.sources import bag_msgs as msgs
from hbvs.sources.frame_tally import StampGaps, stamp_gaps
from hbvs.sources.frames import BadFrame
from hbvs.sources.ros2 import choose_calibration

#: Most topics a message lists.
LISTED = 8


def is_bag(path: Path) -> bool:
    """Whether a path is a ROS 2 bag: a folder with ``metadata.yaml``, or a ``.mcap`` or
    ``.db3`` file.
    """
    path = Path(path)
    if path.is_dir():
        return (path / "metadata.yaml").exists()
    return path.suffix.lower() in msgs.STORAGE_SUFFIXES


def _listed(topics: list[str]) -> str:
    if not topics:
        return "none"
    more = f" and {len(topics) - LISTED} more" if len(topics) > LISTED else ""
    return ", ".join(topics[:LISTED]) + more


#: The storage files of a rosbag2 folder.
STORAGE_GLOBS = ("*.mcap", "*.db3", "metadata.yaml")


def _storage(path: Path) -> Path:
    """What the reader opens for ``path``: the path itself, or, for a rosbag2 folder whose name
    ends ``.bag`` (which the reader would take for a ROS 1 bag), its one storage file.

    Raises
    ------
    InputError
        The bag, or a storage file in its folder, is not a regular file (a pipe, a device:
        reading one would block); a folder named ``.bag`` holds several storage files.
    """
    files = [path] if not path.is_dir() else [p for g in STORAGE_GLOBS for p in path.glob(g)]
    for f in files:
        if f.exists() and not f.is_file():
            raise InputError(
                f"the ROS 2 bag {path}: {f.name} is not a regular file (a pipe or a device?): "
                "give a recorded bag"
            )
    if not path.is_dir() or path.suffix.lower() != ".bag":
        return path
    stored = [f for f in files if f.suffix in (".mcap", ".db3")]
    if len(stored) != 1:
        raise InputError(
            f"the ROS 2 bag {path} holds {len(stored)} storage files and its name ends .bag, "
            "which is read as a ROS 1 bag: rename the folder without .bag"
        )
    return stored[0]


class BagSource(Closing):
    """The frames of one image topic of a ROS 2 bag (a :class:`~hbvs.sources.camera.Source`).

    Everything that can be checked without reading frames is checked on opening: the bag opens,
    the topic is there, of an image type, and holds messages; the camera_info topic, if one is
    named, is there and holds ``sensor_msgs/CameraInfo``. A frame that does not decode is a bad
    frame, as in :class:`~hbvs.sources.camera.FolderSource`: left out with ``skip_bad`` (named
    in :attr:`skipped` as ``TOPIC#N``, ``N`` counting from 0), else :meth:`read` raises
    :class:`~hbvs.sources.frames.BadFrame`; :attr:`error` says why the replay ended early.

    Parameters
    ----------
    path : pathlib.Path
        The bag's folder, or its ``.mcap`` or ``.db3`` file.
    image_topic : str, optional
        Default: the bag's only image topic.
    info_topic : str, optional
        The ``CameraInfo`` topic; default: ``camera_info`` beside the image topic (not
        required to exist).
    skip_bad : bool
        Leave out frames that do not decode.

    Raises
    ------
    InputError
        The bag does not open (missing, damaged, not a bag), or a topic is missing, empty or of
        the wrong type.
    """

    def __init__(
        self,
        path: Path,
        image_topic: str | None = None,
        info_topic: str | None = None,
        skip_bad: bool = False,
    ) -> None:
        msgs.require_rosbags("reading a ROS 2 bag")
        self.path = Path(path)
        self.skip_bad = skip_bad
        self.skipped: list[str] = []
        self.error: str | None = None
        self._reader = self._open()
        try:
            self._image = self._image_connection(image_topic)
            self.topic = self._image.topic
            self.count = int(self._image.msgcount)
            self.info_topic = info_topic or info_beside(self.topic)
            self._info = self._info_connection(self.info_topic, required=info_topic is not None)
        except BaseException:
            self.close()
            raise
        self._messages: Iterator[tuple[Any, int, bytes]] | None = None
        self._index = 0
        self._t0: int | None = None
        #: The stamps of the frames read (nanoseconds), for :meth:`frame_gaps`.
        self.stamps_ns: list[int] = []

    def _open(self) -> Any:
        from rosbags.highlevel import AnyReader

        if not self.path.exists():
            raise InputError(f"ROS 2 bag not found: {self.path}")
        where = _storage(self.path)
        reader = AnyReader([where], default_typestore=msgs.typestore())
        try:
            reader.open()
        except Exception as exc:  # rosbags raises many kinds on damaged input
            raise InputError(
                f"cannot read the ROS 2 bag {self.path}: {msgs.one_line(exc)} (a damaged or "
                "unfinished bag, or not a rosbag2 folder, .mcap or .db3 file)"
            ) from None
        return reader

    def _topics(self, types: tuple[str, ...]) -> list[str]:
        return sorted({c.topic for c in self._reader.connections if c.msgtype in types})

    def _image_connection(self, topic: str | None) -> Any:
        images = self._topics(msgs.IMAGE_TYPES)
        if not images:
            raise InputError(
                f"the bag {self.path} has no image topic (sensor_msgs/Image or "
                "CompressedImage): record the camera's images with it"
            )
        if topic is None:
            if len(images) != 1:
                raise InputError(
                    f"the bag {self.path} has {len(images)} image topics ({_listed(images)}): "
                    "name one with --image-topic TOPIC"
                )
            topic = images[0]
        found = [c for c in self._reader.connections if c.topic == topic]
        if not found:
            raise InputError(
                f"the bag {self.path} has no topic {topic}; its image topics: {_listed(images)}"
            )
        kinds = {c.msgtype for c in found}
        usable = [c for c in found if c.msgtype in msgs.IMAGE_TYPES]
        if not usable:
            raise InputError(
                f"the topic {topic} in {self.path} carries {', '.join(sorted(kinds))}, not "
                f"sensor_msgs/Image or CompressedImage; its image topics: {_listed(images)}"
            )
        if len(usable) > 1:
            raise InputError(f"the topic {topic} in {self.path} is recorded with several types")
        if int(usable[0].msgcount) == 0:
            raise InputError(f"the topic {topic} in {self.path} holds no messages")
        return usable[0]

    def _info_connection(self, topic: str, required: bool) -> Any | None:
        found = [c for c in self._reader.connections if c.topic == topic]
        if not found:
            if required:
                infos = _listed(self._topics((msgs.CAMERA_INFO,)))
                raise InputError(
                    f"the bag {self.path} has no topic {topic}; its camera_info topics: {infos}"
                )
            return None
        if found[0].msgtype != msgs.CAMERA_INFO:
            raise InputError(
                f"the topic {topic} in {self.path} carries {found[0].msgtype}, not "
                "sensor_msgs/CameraInfo"
            )
        return found[0]

    def camera(self) -> tuple[bool, Camera | None]:
        """The calibration of the first camera_info: ``(found, camera)``, ``camera`` ``None``
        when it says the camera is not calibrated (``k[0] == 0``).

        Raises
        ------
        InputError
            The camera_info does not decode or is not a usable calibration.
        """
        if self._info is None or int(self._info.msgcount) == 0:
            return False, None
        messages = self._reader.messages(connections=[self._info])
        try:
            _, _, raw = next(messages)
            msg = self._reader.deserialize(raw, self._info.msgtype)
        except StopIteration:
            return False, None
        except Exception as exc:
            raise InputError(
                f"the camera_info on {self.info_topic} does not decode: {msgs.one_line(exc)}"
            ) from None
        finally:
            messages.close()  # one reader, one stream of messages at a time
        return True, camera_from_info(msg)

    def _decode(self, raw: bytes) -> tuple[int, np.ndarray]:
        msg = self._reader.deserialize(raw, self._image.msgtype)
        if self._image.msgtype == msgs.COMPRESSED_IMAGE:
            return msgs.stamp_ns(msg), compressed_to_array(msg)
        return msgs.stamp_ns(msg), image_to_array(msg)

    def _bad(self, name: str, why: str) -> None:
        if not self.skip_bad:
            self.error = (
                f"the bag's frame {name} {why}: fix the recording or add --skip-bad-frames to "
                "leave such frames out"
            )
            raise BadFrame(self.error)
        self.skipped.append(name)

    def _next_raw(self) -> tuple[int, bytes] | None:
        if self._messages is None:
            self._messages = iter(self._reader.messages(connections=[self._image]))
        try:
            _, log_ns, raw = next(self._messages)
        except StopIteration:
            return None
        except Exception as exc:  # damaged storage: nothing after it can be read
            self.error = (
                f"the bag {self.path} is damaged after {self._index} frames ({msgs.one_line(exc)})"
            )
            raise InputError(self.error) from None
        return log_ns, raw

    def read(self) -> tuple[float, np.ndarray]:
        """The next good frame and its time (seconds from the first frame's); raises
        :class:`~hbvs.core.errors.SourceEnded` after the last one.
        """
        while (item := self._next_raw()) is not None:
            log_ns, raw = item
            name = f"{self.topic}#{self._index}"
            self._index += 1
            try:
                stamp, image = self._decode(raw)
            except InputError as exc:
                self._bad(name, f"does not decode ({msgs.one_line(exc)})")
                continue
            except Exception as exc:  # a message that does not deserialize
                self._bad(
                    name, f"does not deserialize ({type(exc).__name__}: {msgs.one_line(exc)})"
                )
                continue
            ns = stamp or log_ns
            self._t0 = ns if self._t0 is None else self._t0
            self.stamps_ns.append(ns)
            return (ns - self._t0) / 1e9, image
        raise SourceEnded(f"end of the bag's frames ({self._index} on {self.topic} in {self.path})")

    def frame_gaps(self) -> StampGaps:
        """The frames missing between the stamps of those read (a recording that lost frames
        on the way: :func:`~hbvs.sources.frame_tally.stamp_gaps`).
        """
        return stamp_gaps(np.asarray(self.stamps_ns, dtype=float) / 1e9)

    @property
    def first_stamp_ns(self) -> int | None:
        """The first frame's stamp (nanoseconds; :meth:`read`'s times count from it), once read."""
        return self._t0

    def close(self) -> None:
        """Close the bag."""
        reader, self._reader = getattr(self, "_reader", None), None
        if reader is not None and reader.stack is not None:
            reader.close()


#: What to do when a bag has no camera_info (the end of the error message).
BAG_REMEDY = "--calibration FILE or --camera-info-topic TOPIC"


def bag_camera(calibration: Path | None, source: BagSource) -> Camera:
    """The calibration of a bag replay, chosen as for a live camera
    (:func:`~hbvs.sources.ros2.choose_calibration`): the ``--calibration`` file if given (a
    camera_info in the bag that disagrees with it, or cannot be used, gives one
    :class:`~hbvs.core.errors.HbvsWarning`), else the bag's camera_info.

    Raises
    ------
    InputError
        No file, and no calibrated camera_info in the bag.
    """
    given = load_camera(calibration) if calibration is not None else None
    try:
        found, info = source.camera()
    except InputError as exc:  # there, but no usable calibration
        found, info = True, exc
    where = f"{source.info_topic} in the bag"
    return choose_calibration(given, calibration, found, info, where, BAG_REMEDY)


def open_bag_camera(
    path: Path,
    calibration: Path | None,
    image_topic: str | None = None,
    info_topic: str | None = None,
    skip_bad: bool = False,
) -> tuple[BagSource, Camera]:
    """A bag's frames and their calibration (:func:`bag_camera`); the bag is closed again
    when the calibration cannot be had.
    """
    source = BagSource(path, image_topic, info_topic, skip_bad)
    try:
        return source, bag_camera(calibration, source)
    except BaseException:
        source.close()
        raise
