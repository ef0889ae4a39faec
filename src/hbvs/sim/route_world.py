"""The simulated world of routes: camera frames in the arena, registration of frames to
keys (images or points), and the hand that drives a shipped shape while a route is taught.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from hbvs.config import SimConfig
from hbvs.control.base import Command, Status
from hbvs.core.errors import ConfigError
from hbvs.core.geometry import Pose
from hbvs.core.measurement import Measurement
from hbvs.route.geometry import point_at, project_on_path, relative_pose
from hbvs.route.sensor import Frame, ImageRegistrar, Registrar
from hbvs.route.shapes import RoutePath
from hbvs.runtime.loop import LoopTiming
from hbvs.runtime.step import Sight
from hbvs.sim.arena import arena_points, arena_scene, arena_surfaces
from hbvs.sim.build import physics_of, sensor_effects
from hbvs.sim.render import Renderer
from hbvs.sim.route_points import PointsRegistrar
from hbvs.sim.world import World

if TYPE_CHECKING:
    from hbvs.sim.mujoco_world import Physics


class PathDriver:
    """The simulator's hand on the joystick: pure pursuit on the true pose along a path.

    Parameters
    ----------
    path : RoutePath
        The path to drive.
    world : World
        Whose true pose it reads.
    speed_m_s, lookahead_m : float
        Speed, and the path point it steers toward.
    """

    name = "path_driver"
    telemetry_fields = ("s_m",)

    def __init__(self, path: RoutePath, world: World, speed_m_s: float, lookahead_m: float):
        self.path = path
        self.world = world
        self.speed = speed_m_s
        self.lookahead = lookahead_m
        self.reset()

    def reset(self) -> None:
        """Start at the path's beginning."""
        self.s = 0.0

    def update(self, measurement: Measurement) -> Command:
        """Steer toward the path point ``lookahead_m`` ahead of the true pose's place."""
        pose, path = self.world.pose, self.path
        self.s, _, _ = project_on_path(
            path.xz, path.s, (pose.x, pose.z), self.s - 0.02, self.s + 0.1
        )
        left = path.length_m - self.s
        if left <= 0.005:
            return Command.stop(Status.CONVERGED, "taught the whole route", s_m=self.s)
        target = point_at(path.xz, path.s, self.s + min(self.lookahead, left + 0.02))
        ahead = relative_pose(pose, Pose(float(target[0]), float(target[1]), 0.0))
        bearing = math.atan2(-ahead.x, ahead.z)
        distance = max(math.hypot(ahead.x, ahead.z), 1e-3)
        v = self.speed * min(1.0, left / 0.05 + 0.2)
        w = v * 2.0 * math.sin(bearing) / distance
        return Command(v, w, Status.RUNNING, "", {"s_m": self.s})

    def summary_state(self) -> dict[str, Any]:
        """How far along the path the drive got."""
        return {"taught_m": self.s}


class FrameSensor:
    """The loop's sensor while teaching: the frame, nothing measured (the teacher registers)."""

    def __init__(self, grab: Any) -> None:
        self.grab = grab

    def sense(self, t: float) -> Sight:
        """The frame at ``t``."""
        frame = self.grab(t)
        return Sight(Measurement.invalid(t, "teaching"), frame.image)

    def measure(self, t: float) -> Measurement:
        """Nothing is measured while teaching."""
        return self.sense(t).measurement


def route_physics(config: SimConfig, world: World) -> Physics | None:
    """The arena as a MuJoCo world (its floor under the wheels), or ``None`` for the
    kinematic engine.
    """
    if config.world.engine != "mujoco":
        return None
    arena = config.route.arena
    scene = arena_scene(arena)
    names = [surface[0] for surface in arena_surfaces(arena)]
    named = list(zip(names, scene.planes, strict=True))
    return physics_of(config, world, named, scene.background, arena.texture_px_per_m)


def grabber(
    config: SimConfig, world: World, rng: np.random.Generator, physics: Physics | None = None
) -> Any:
    """``grab(t) -> Frame`` at the world's pose: rendered images (by MuJoCo with ``physics``),
    or the pose alone.
    """
    if config.fidelity == "points":
        return lambda t: Frame(t, None, world.pose)
    if physics is not None:
        from hbvs.sim.mujoco_world import MujocoRenderer

        renderer: Renderer | MujocoRenderer = MujocoRenderer(physics, world.camera, rng=rng)
    else:
        renderer = Renderer(arena_scene(config.route.arena), world.camera, rng=rng)
    effects = sensor_effects(config.sensor)
    faults = config.faults

    def grab(t: float) -> Frame:
        fx = effects
        fx = replace(fx, gain=fx.gain * faults.gain(t))
        image = renderer.render(world.pose, fx, rng)
        cam = world.camera
        if (box := faults.occluder_px(t, cam.width, cam.height)) is not None:
            x0, y0, x1, y1 = box
            image[y0:y1, x0:x1] = 30
        return Frame(t, image, world.pose)

    return grab


def make_registrar(config: SimConfig, world: World, rng: np.random.Generator) -> Registrar:
    """The fidelity's registrar: the arena's points, or the vision front end on images."""
    if config.fidelity == "points":
        return PointsRegistrar(
            world.camera,
            arena_points(config.route.arena, rng),
            config.points.noise_px,
            config.points.outlier_fraction,
            config.vision.homography,
            rng,
        )
    return ImageRegistrar(world.camera, config.vision)


def check_fidelity(config: SimConfig) -> None:
    """Refuse the model fidelity: a route needs frames (images or points) to register."""
    if config.fidelity == "model":
        raise ConfigError("routes are taught and repeated in image or points fidelity, not model")


def route_timing(config: SimConfig, seconds: float) -> LoopTiming:
    """The loop's timing, its time limit at least ``seconds``."""
    timing = LoopTiming.from_config(config.loop)
    return replace(timing, duration_s=max(timing.duration_s, seconds))
