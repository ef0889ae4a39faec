"""Observers only a simulation has: the target's visibility from the truth, and the video of the
camera view beside the path.
"""

from __future__ import annotations

import math
from pathlib import Path

from hbvs.config import SimConfig
from hbvs.control.base import Status
from hbvs.core.geometry import Pose, wrap_angle
from hbvs.core.unicycle import integrate_unicycle
from hbvs.runtime.step import RunInfo, Step
from hbvs.sim.world import World


class ViewWatch:
    """Counts, from the true pose, the steps where the target's centre is out of view, and the
    steps the controller held for want of a measurement.

    The target's centre is the wall point on the target camera's optical axis; it is in view
    when it projects inside the current image, in front of the camera.
    """

    def __init__(self, world: World) -> None:
        self.world = world
        self.out_of_view = 0
        self.held = 0

    def start(self, run: RunInfo) -> None:
        """Nothing to do."""

    def step(self, step: Step) -> None:
        """Look at one step."""
        from hbvs.sim.sensors import project

        cam = self.world.camera
        pose = step.truth if step.truth is not None else self.world.pose
        pix, front = project(cam, pose, self.world.wall.centre[None, :])
        if not (front[0] and cam.contains(pix)[0]):
            self.out_of_view += 1
        if step.command.status is Status.HOLD:
            self.held += 1

    def close(self) -> None:
        """Nothing to do."""


class Travel:
    """How far the wheels took the robot: distance driven and total turning.

    Each step's applied ``(v, w)`` holds until the next step, so the run's travel is the sum of
    ``|v| dt`` and ``|w| dt`` over its steps (a kidnap, which no wheel drives, is not counted;
    slip is: the wheels turned).

    Attributes
    ----------
    path_m : float
        Distance driven, forward and backward alike, metres.
    turn_rad : float
        Total turning, either way, radians.
    """

    def __init__(self) -> None:
        self.path_m = 0.0
        self.turn_rad = 0.0
        self._last: tuple[float, float, float] | None = None

    def start(self, run: RunInfo) -> None:
        """Nothing to do."""

    def step(self, step: Step) -> None:
        """Add the travel since the last step."""
        if self._last is not None:
            t, v, w = self._last
            dt = max(0.0, step.t - t)
            self.path_m += abs(v) * dt
            self.turn_rad += abs(w) * dt
        v, w = step.applied
        finite = math.isfinite(v) and math.isfinite(w)
        self._last = (step.t, v, w) if finite else (step.t, 0.0, 0.0)

    def close(self) -> None:
        """Nothing to do."""


class Odometry:
    """Dead reckoning from the wheels beside the truth: where the odometry thinks the robot is.

    The applied ``(v, w)`` of each step (what the wheels made: the joints' turn in the MuJoCo
    world) is integrated from the first step's true pose over the time to the next step; at
    every step :attr:`drift` is how far that estimate is from the true pose (slip, worn
    wheels, a kidnap).

    Attributes
    ----------
    drift : tuple of float or None
        Distance (metres) and heading difference (degrees) at the last step seen.
    """

    def __init__(self) -> None:
        self.drift: tuple[float, float] | None = None
        self._pose: Pose | None = None
        self._last: tuple[float, float, float] | None = None

    def start(self, run: RunInfo) -> None:
        """Nothing to do."""

    def step(self, step: Step) -> None:
        """Integrate the last step's wheels up to this step, and compare with the truth."""
        truth = step.truth
        if truth is None:
            return
        if self._pose is None:
            self._pose = truth
        elif self._last is not None:
            t, v, w = self._last
            self._pose = integrate_unicycle(self._pose, v, w, max(0.0, step.t - t))
        v, w = step.applied
        finite = math.isfinite(v) and math.isfinite(w)
        self._last = (step.t, v, w) if finite else (step.t, 0.0, 0.0)
        dist = math.hypot(self._pose.x - truth.x, self._pose.z - truth.z)
        turn = abs(math.degrees(float(wrap_angle(self._pose.phi - truth.phi))))
        self.drift = (dist, turn)

    def close(self) -> None:
        """Nothing to do."""


class SimVideo:
    """An MP4 of the run: the camera view (the step's image and matches in the image fidelity,
    a rendering of the true pose otherwise) beside a top-down drawing of the path.

    Parameters
    ----------
    path : pathlib.Path
        The MP4 to write.
    config : SimConfig
        The run's configuration (rate, scene, fidelity).
    world : World
        The simulated world (wall, camera, start).
    """

    def __init__(self, path: Path, config: SimConfig, world: World) -> None:
        self.path = Path(path)
        self.config = config
        self.world = world
        self._writer = None
        self._top = None
        self._renderer = None

    def start(self, run: RunInfo) -> None:
        """Open the video writer (and, outside the image fidelity, a renderer)."""
        from hbvs.sim.build import build_scene
        from hbvs.sim.render import Renderer
        from hbvs.sim.video import TopDownView, VideoWriter

        cam = self.world.camera
        self._top = TopDownView(self.world.wall, self.world.start, cam.height, cam.hfov)
        self._writer = VideoWriter(
            self.path, self.config.loop.rate_hz, (cam.width + cam.height, cam.height)
        )
        if self.config.fidelity != "image":
            self._renderer = Renderer(build_scene(self.config).scene, cam)

    def step(self, step: Step) -> None:
        """Write one frame."""
        from hbvs.sim.sensors import draw_camera_panel
        from hbvs.sim.video import compose

        cam, pose, command = self.world.camera, step.truth, step.command
        if self._renderer is None:
            panel = draw_camera_panel(step.image, step.estimate, cam)
        else:
            panel = draw_camera_panel(self._renderer.render(pose), None, cam)
        caption = (
            f"t {step.t:6.1f} s  v {command.v:+.3f} m/s  w {command.w:+.3f} rad/s  {command.status}"
        )
        self._writer.write(compose(panel, self._top.draw(pose), caption))

    def close(self) -> None:
        """Finish the file."""
        if self._writer is not None:
            self._writer.close()
