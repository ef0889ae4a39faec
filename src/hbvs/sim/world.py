"""The virtual world the simulator's sensor and drive share: scene, camera, robot pose."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from hbvs.core.camera import Camera
from hbvs.core.errors import ConfigError
from hbvs.core.geometry import Pose, homography_from_pose, plane_normal, rotation
from hbvs.core.lifetime import Stopping
from hbvs.core.unicycle import integrate_unicycle
from hbvs.robot.diffdrive import DiffDrive


@dataclass(frozen=True)
class Wall:
    """A flat, textured wall: the plane ``n . X = d`` in the target frame.

    Attributes
    ----------
    distance_m : float
        Distance ``d`` of the plane from the target camera centre, metres.
    tilt_rad : float
        Turn of the wall about the vertical axis, radians; its normal is
        ``(sin(tilt), 0, cos(tilt))``. 0 faces the target camera squarely.
    width_m, height_m : float
        Extent of the wall around the point where the target's optical axis meets it.
    """

    distance_m: float = 0.5
    tilt_rad: float = 0.0
    width_m: float = 1.2
    height_m: float = 0.8

    def __post_init__(self) -> None:
        if self.distance_m <= 0:
            raise ConfigError(f"wall distance must be positive, got {self.distance_m} m")
        if abs(self.tilt_rad) >= math.radians(80):
            raise ConfigError("wall tilt must be within +-80 degrees")

    @property
    def normal(self) -> np.ndarray:
        """Unit normal in the target frame."""
        return plane_normal(self.tilt_rad)

    @property
    def centre(self) -> np.ndarray:
        """Where the target camera's optical axis meets the wall, target frame, metres."""
        return np.array([0.0, 0.0, self.distance_m / self.normal[2]])

    @property
    def horizontal_axis(self) -> np.ndarray:
        """Unit vector along the wall, in the x-z plane, target frame."""
        n = self.normal
        return np.array([n[2], 0.0, -n[0]])

    def ends_xz(self) -> np.ndarray:
        """The wall's two ends seen from above, ``[[x, z], [x, z]]`` metres (for plots)."""
        half = 0.5 * self.width_m * self.horizontal_axis
        ends = np.array([self.centre - half, self.centre + half])
        return ends[:, [0, 2]]


#: :func:`visibility_problem`'s answer for a camera turned away from the target (a controller
#: that searches can start so).
BEHIND_CAMERA = "the target is behind the camera"


def visibility_problem(pose: Pose, wall: Wall) -> str:
    """Why a camera at ``pose`` cannot see the wall at all, or ``""`` if it is in front of it."""
    p = np.array([pose.x, 0.0, pose.z])
    if float(wall.normal @ p) >= wall.distance_m:
        return "the camera is at or beyond the wall"
    depth = float((rotation(pose.phi) @ (wall.centre - p))[2])
    if depth <= 0.0:
        return BEHIND_CAMERA
    return ""


class World:
    """Scene, camera and the robot's true pose (the only mutable part) at simulated time ``t``.

    Parameters
    ----------
    camera : Camera
        The robot's camera (intrinsics as the world renders them).
    wall : Wall
        The scene plane.
    start : Pose
        Initial robot pose.
    """

    def __init__(self, camera: Camera, wall: Wall, start: Pose) -> None:
        self.camera = camera
        self.wall = wall
        self.start = start
        self.pose = start
        self.t = 0.0

    def homography(self, pose: Pose | None = None) -> np.ndarray:
        """Exact pixel homography ``H_cur_from_target`` at ``pose`` (default: the current one)."""
        return homography_from_pose(
            self.pose if pose is None else pose,
            self.camera.K,
            self.wall.distance_m,
            self.wall.normal,
        )


class SimDrive(Stopping):
    """The simulator's drive: the unicycle moves the world's pose, within wheel limits.

    With ``whole_steps`` the wheels behave as the e-puck's stepper motors do: the speed each
    wheel is sent is a whole number of steps per second (the firmware's ``D`` command takes
    integers), and a wheel advances in whole steps, so a slow command moves nothing for a while
    and then one step at once.

    Parameters
    ----------
    world : World
        The world whose pose the drive moves.
    robot : DiffDrive
        Wheel geometry and limits.
    whole_steps : bool
        Quantise the wheels to whole motor steps (default: continuous wheels).
    events : sequence of callable
        World events (:class:`~hbvs.sim.faults.Kidnap`): ``event(pose, t) -> pose``, applied
        in order at each step's time ``t = k dt`` before the robot moves on.
    slip : tuple of float
        ``(scale, drift)``: the robot moves ``1 + scale`` times what its wheels were set to
        and turns ``drift`` rad more for each metre its wheels roll (the mean of both: wheel
        wear, slip; a slow pivot drifts little); what ``apply`` returns, the odometry, does
        not know it.
    """

    def __init__(
        self,
        world: World,
        robot: DiffDrive,
        whole_steps: bool = False,
        events: Sequence[Callable[[Pose, float], Pose]] = (),
        slip: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        self.world = world
        self.slip = slip
        self.robot = robot
        self.whole_steps = whole_steps
        self.events = tuple(events)
        self.steps = 0
        self.stopped = False
        self._owed = (0.0, 0.0)  # fractions of a step each wheel has been commanded, not moved

    def limit(self, v: float, w: float) -> tuple[float, float]:
        """The command the wheels can carry out (curvature kept)."""
        return self.robot.limit(v, w)

    def apply(self, v: float, w: float, dt: float) -> tuple[float, float]:
        """Drive at ``(v, w)`` for ``dt`` seconds (exact arc), after the step's world events;
        returns the body velocity the wheels made (their whole steps, with ``whole_steps``).
        """
        for event in self.events:
            self.world.pose = event(self.world.pose, self.steps * dt)
        self.steps += 1
        if self.whole_steps and dt > 0:
            v, w = self._stepped(v, w, dt)
        scale, drift = self.slip
        rolled = 0.5 * sum(abs(s) for s in self.robot.wheel_speeds(v, w))  # m/s of the wheels
        true_v, true_w = v * (1 + scale), w * (1 + scale) + drift * rolled
        self.world.pose = integrate_unicycle(self.world.pose, true_v, true_w, dt)
        self.world.t += dt
        self.stopped = v == 0.0 and w == 0.0
        return v, w

    def _stepped(self, v: float, w: float, dt: float) -> tuple[float, float]:
        """The body velocity of the whole steps the wheels make in ``dt`` at ``(v, w)``."""
        rates = (round(r) for r in self.robot.to_steps(v, w))
        owed = [o + r * dt for o, r in zip(self._owed, rates, strict=True)]
        # a whole step once a wheel is owed one (rounding error in the sum is not a step short)
        moved = [float(math.trunc(o + math.copysign(1e-9, o))) for o in owed]
        self._owed = (owed[0] - moved[0], owed[1] - moved[1])
        return self.robot.from_steps(moved[0] / dt, moved[1] / dt)

    def stop(self) -> None:
        """Stop the robot (a stopped stepper keeps no fraction of a step)."""
        self.stopped = True
        self._owed = (0.0, 0.0)

    def truth(self) -> Pose:
        """The true pose, for the log."""
        return self.world.pose
