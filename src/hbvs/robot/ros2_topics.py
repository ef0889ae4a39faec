"""ROS 2 topic names for a run: presets for the e-puck setups, a namespace, the spec syntax.

Pure names, no ``rclpy``. A spec names a topic after ``ros2:`` (``--robot ros2:cmd_vel``,
``--camera ros2:/camera/image_color``) or leaves it out (``--robot ros2``), and then the preset
(or the plain defaults ``cmd_vel`` and ``image_raw``) gives it. Relative names (no leading ``/``)
are placed in the namespace; absolute names are used as they are. An image topic ending in
``/compressed`` carries ``sensor_msgs/CompressedImage`` (the ``image_transport`` convention), any
other ``sensor_msgs/Image``; its ``camera_info`` sits beside it: ``/ns/image_raw/compressed`` ->
``/ns/camera_info``, ``/camera/image_color`` -> ``/camera/camera_info``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from hbvs.core.errors import ConfigError


@dataclass(frozen=True)
class Ros2Preset:
    """The topics of one robot setup, relative to the namespace.

    Attributes
    ----------
    cmd_vel : str
        Velocity commands (``geometry_msgs/Twist`` or ``TwistStamped``).
    image : str
        Camera images (``sensor_msgs/Image``, or ``CompressedImage`` when it ends in
        ``/compressed``).
    camera_info : str
        The camera's ``sensor_msgs/CameraInfo``.
    description : str
        What the preset is for (help texts and docs).
    """

    cmd_vel: str
    image: str
    camera_info: str
    description: str


#: The setups ``--ros2-preset`` names.
PRESETS: dict[str, Ros2Preset] = {
    "epuck_ros2": Ros2Preset(
        "cmd_vel",
        "image_raw/compressed",
        "camera_info",
        "e-puck2 with a Pi-puck running epuck_ros2 (JPEG camera)",
    ),
    "webots_epuck": Ros2Preset(
        "cmd_vel",
        "camera/image_color",
        "camera/camera_info",
        "the e-puck in Webots through webots_ros2_epuck (bgra8 camera)",
    ),
}

#: The topics without a preset.
DEFAULTS = Ros2Preset("cmd_vel", "image_raw", "camera_info", "any ROS 2 robot")

_TOKEN = r"[A-Za-z_][A-Za-z0-9_]*"
_NAME = re.compile(rf"/?{_TOKEN}(/{_TOKEN})*")


def is_ros2_spec(spec: str) -> bool:
    """Whether a ``--robot`` or ``--camera`` spec names ROS 2 (``ros2`` or ``ros2:TOPIC``)."""
    return spec == "ros2" or spec.startswith("ros2:")


def spec_topic(spec: str) -> str:
    """The topic a ``ros2[:TOPIC]`` spec names (``""`` when it names none)."""
    return spec.partition(":")[2]


def _check_name(name: str, what: str) -> str:
    if not _NAME.fullmatch(name):
        raise ConfigError(
            f"{what} {name!r} is not a ROS 2 name: use letters, digits and '_' in parts "
            "separated by '/', each part starting with a letter or '_' (e.g. /robot1/cmd_vel)"
        )
    return name


def resolve(name: str, namespace: str = "") -> str:
    """The absolute topic: ``name`` if it starts with ``/``, else ``/namespace/name``."""
    _check_name(name, "topic")
    if name.startswith("/"):
        return name
    ns = namespace.strip("/")
    if ns:
        _check_name(ns, "namespace")
        return f"/{ns}/{name}"
    return f"/{name}"


def is_compressed(topic: str) -> bool:
    """Whether an image topic carries ``sensor_msgs/CompressedImage`` (ends in ``/compressed``)."""
    return topic.endswith("/compressed")


def info_beside(image_topic: str) -> str:
    """The ``camera_info`` topic beside an image topic (``image_transport``'s convention)."""
    base = image_topic.removesuffix("/compressed")
    parent = base.rpartition("/")[0]
    return f"{parent}/camera_info"


@dataclass(frozen=True)
class Ros2Options:
    """What a ROS 2 run names beyond its specs: a preset, a namespace, a camera_info topic.

    Attributes
    ----------
    preset : str or None
        A key of :data:`PRESETS`, or ``None`` for the plain defaults.
    namespace : str
        Placed before every relative topic (``""``: none).
    camera_info : str or None
        The ``camera_info`` topic; ``None``: the preset's (with a preset), else beside the
        image topic.
    wait_s : float
        How long to wait for ``camera_info`` when no calibration file is given, seconds.
    """

    preset: str | None = None
    namespace: str = ""
    camera_info: str | None = None
    wait_s: float = 10.0

    def __post_init__(self) -> None:
        if self.preset is not None and self.preset not in PRESETS:
            raise ConfigError(
                f"unknown ROS 2 preset {self.preset!r}: choose one of {', '.join(PRESETS)}"
            )
        if self.namespace.strip("/"):
            _check_name(self.namespace.strip("/"), "namespace")
        if not self.wait_s > 0:
            raise ConfigError(f"the camera_info wait must be positive, got {self.wait_s}")

    @property
    def topics(self) -> Ros2Preset:
        """The preset's topics (the defaults without a preset)."""
        return PRESETS[self.preset] if self.preset else DEFAULTS

    def command_topic(self, spec: str = "ros2") -> str:
        """The absolute ``cmd_vel`` topic of a ``--robot ros2[:TOPIC]`` spec."""
        return resolve(spec_topic(spec) or self.topics.cmd_vel, self.namespace)

    def image_topic(self, spec: str = "ros2") -> str:
        """The absolute image topic of a ``--camera ros2[:TOPIC]`` spec."""
        return resolve(spec_topic(spec) or self.topics.image, self.namespace)

    def robot_spec(self, spec: str) -> str:
        """A ``--robot`` spec with its ROS 2 topic resolved (``ros2:/ns/cmd_vel``); other specs
        unchanged.
        """
        return f"ros2:{self.command_topic(spec)}" if is_ros2_spec(spec) else spec

    def camera_spec(self, spec: str) -> str:
        """A ``--camera`` spec with its ROS 2 topic resolved; other specs unchanged."""
        return f"ros2:{self.image_topic(spec)}" if is_ros2_spec(spec) else spec

    def info_topic(self, spec: str = "ros2") -> str:
        """The absolute ``camera_info`` topic for a ``--camera ros2[:TOPIC]`` spec."""
        if self.camera_info:
            return resolve(self.camera_info, self.namespace)
        if self.preset and not spec_topic(spec):
            return resolve(self.topics.camera_info, self.namespace)
        return info_beside(self.image_topic(spec))
