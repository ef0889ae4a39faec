"""Build the simulated world and its sensor from a configuration."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hbvs.config import SimConfig
from hbvs.config.sections import SceneConfig, SensorConfig
from hbvs.core.camera import Camera
from hbvs.core.errors import ConfigError, EstimationError
from hbvs.core.geometry import Pose
from hbvs.core.imageio import read_image
from hbvs.runtime.step import Sensor

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from hbvs.core.lifetime import Stopping
    from hbvs.sim.mujoco_world import Physics
from hbvs.sim.faults import slip
from hbvs.sim.model import ModelSensor
from hbvs.sim.render import Renderer, SensorEffects
from hbvs.sim.room import room_planes, room_points, room_surfaces, surface_texture
from hbvs.sim.scene import (
    Scene,
    TexturedPlane,
    add_rig,
    load_texture,
    newspaper_texture,
    wall_plane,
)
from hbvs.sim.sensors import ImageSensor, PointsSensor, project, sample_wall_points
from hbvs.sim.world import SimDrive, Wall, World
from hbvs.vision.interpret import Interpreter
from hbvs.vision.rig import RigModel
from hbvs.vision.tracking import make_estimator


def make_wall(scene: SceneConfig) -> Wall:
    """The wall of the simulated world, from the ``[scene]`` table."""
    return Wall(
        scene.wall_distance_m,
        math.radians(scene.wall_tilt_deg),
        scene.wall_width_m,
        scene.wall_height_m,
    )


def sensor_effects(sensor: SensorConfig) -> SensorEffects:
    """The renderer's sensor effects, from the ``[sensor]`` table."""
    return SensorEffects(
        sensor.noise_std, sensor.blur_sigma, sensor.gain, sensor.offset, sensor.gamma
    )


def build_camera(config: SimConfig) -> Camera:
    """The simulated camera: ideal intrinsics of the field of view, the configured distortion."""
    ideal = config.camera.camera()
    return Camera(ideal.width, ideal.height, ideal.K, np.array(config.sensor.distortion))


@dataclass(frozen=True)
class SimScene:
    """The rendered scene and, with a rig, its inner corners in the target frame.

    Attributes
    ----------
    scene : Scene
        Planes and background.
    wall : TexturedPlane
        The wall (the first plane).
    rig_points : numpy.ndarray or None
        The rig's inner corners, row by row, N x 3 metres (target frame).
    """

    scene: Scene
    wall: TexturedPlane
    rig_points: np.ndarray | None


def rig_points(config: SimConfig) -> np.ndarray | None:
    """The rig's inner corners, row by row, N x 3 metres in the target frame (or ``None``)."""
    sc = config.scene
    if not sc.rig:
        return None
    rp = config.vision.rig
    wall = make_wall(sc)
    centre = wall.centre + sc.rig_x_m * wall.horizontal_axis + np.array([0.0, sc.rig_y_m, 0.0])
    gx, gy = np.meshgrid(
        np.arange(rp.cols) - (rp.cols - 1) / 2, np.arange(rp.rows) - (rp.rows - 1) / 2
    )
    return (
        centre
        + np.outer(gx.ravel() * rp.square_m, wall.horizontal_axis)
        + np.outer(gy.ravel() * rp.square_m, [0.0, 1.0, 0.0])
    )


def build_scene(config: SimConfig) -> SimScene:
    """The wall with its texture (generated or loaded) and the optional rig."""
    sc = config.scene
    wall = make_wall(sc)
    if sc.texture == "newspaper":
        w = int(round(sc.wall_width_m * sc.texture_px_per_m))
        h = int(round(sc.wall_height_m * sc.texture_px_per_m))
        texture = newspaper_texture(w, h, sc.texture_seed)
    else:
        texture = load_texture(Path(sc.texture))
    plane = wall_plane(wall, texture)
    if sc.rig:
        rp = config.vision.rig
        centre_px = (
            (texture.shape[1] - 1) / 2 + sc.rig_x_m * plane.ppm,
            (texture.shape[0] - 1) / 2 + sc.rig_y_m * plane.ppm,
        )
        plane = wall_plane(
            wall, add_rig(texture, plane.ppm, rp.cols, rp.rows, rp.square_m, centre_px)
        )
    room = room_planes(sc.room, wall) if sc.room.enabled else ()
    return SimScene(Scene((plane, *room), sc.background), plane, rig_points(config))


def build_sensor(
    config: SimConfig,
    world: World,
    rng: np.random.Generator,
    sim_scene: SimScene | None = None,
    physics: Physics | None = None,
) -> Sensor:
    """The sensor of the configured fidelity, looking at ``world`` (in image fidelity, drawn by
    MuJoCo from ``physics`` when given, else by the plane renderer).

    Raises
    ------
    ConfigError
        The target image cannot be used (too little texture, rig not found, wrong size).
    """
    if config.fidelity == "model":
        return ModelSensor(world, config.noise.homography_px, config.noise.epipole_px, rng)
    corners_3d = rig_points(config)
    if config.vision.epipoles == "rig" and corners_3d is None:
        raise ConfigError("the rig epipole source needs a rig in the scene: add --rig")
    if config.fidelity == "points":
        rig = None
        if corners_3d is not None:
            target_corners, _ = project(world.camera, Pose(0.0, 0.0, 0.0), corners_3d)
            noisy = target_corners + rng.normal(0.0, config.points.noise_px, target_corners.shape)
            rig = RigModel(noisy, world.camera, config.vision.rig)
        wall = world.wall
        points = sample_wall_points(
            wall.width_m, wall.height_m, wall.centre, wall.horizontal_axis, config.points.count, rng
        )
        sensor = PointsSensor(
            world,
            points,
            Interpreter(world.camera, config.vision, rig),
            config.points.noise_px,
            config.points.outlier_fraction,
            config.vision.homography,
            config.faults,
            rng,
            corners_3d,
        )
        room = config.scene.room
        if room.enabled:
            sensor.distract(room_points(room, wall, 200, rng), room.false_matches)
        return sensor
    effects = sensor_effects(config.sensor)
    if physics is not None:
        from hbvs.sim.mujoco_world import MujocoRenderer

        renderer: Renderer | MujocoRenderer = MujocoRenderer(physics, world.camera, effects, rng)
    else:
        sim_scene = sim_scene or build_scene(config)
        renderer = Renderer(sim_scene.scene, world.camera, effects, rng)
    if config.scene.target_image:
        target = read_image(Path(config.scene.target_image), grey=True)
    else:
        target = renderer.render(Pose(0.0, 0.0, 0.0))
    try:
        estimator = make_estimator(target, world.camera, config.vision)
    except EstimationError as exc:
        raise ConfigError(f"the target image cannot be used: {exc}") from None
    return ImageSensor(
        world, renderer, estimator, sensor_effects(config.sensor), config.faults, rng
    )


def check_engine(config: SimConfig) -> None:
    """Refuse, before any work, a world engine this machine cannot run (one line: what to
    install).

    Raises
    ------
    ConfigError
        ``[world] engine = "mujoco"`` without the ``mujoco`` package or an offscreen OpenGL.
        (The camera's size is bounded by the configuration: at most 4096x4096, which the
        MuJoCo world renders; 8192x8192 took 19.8 GB.)
    """
    if config.world.engine == "mujoco":
        from hbvs.sim.gl import check_rendering

        check_rendering()


def build_physics(
    config: SimConfig, world: World, sim_scene: SimScene | None = None
) -> Physics | None:
    """The MuJoCo physics of the configured homing world (``None`` for the kinematic engine).

    The scene's planes are the kinematic world's (the wall with its texture or rig, the room's
    walls); the room's floor becomes the physical floor, at the camera's height below the
    camera, under the wheels; the clutter stands before the target wall. The robot starts with
    its camera at the world's start.

    Raises
    ------
    ConfigError
        MuJoCo or its offscreen rendering is missing, or the world does not fit the scene.
    """
    if config.world.engine != "mujoco":
        return None
    sim_scene = sim_scene or build_scene(config)
    sc = config.scene
    named = [("wall", sim_scene.wall)]
    if sc.room.enabled:
        names = [surface[0] for surface in room_surfaces(sc.room, world.wall)]
        named += list(zip(names, room_planes(sc.room, world.wall), strict=True))
    wall = world.wall
    clutter = (wall.centre, wall.horizontal_axis, wall.width_m)
    return physics_of(config, world, named, sc.background, sc.room.texture_px_per_m, clutter)


def physics_of(
    config: SimConfig,
    world: World,
    surfaces: Sequence[tuple[str, TexturedPlane]],
    background: int,
    floor_ppm: float,
    clutter_wall: tuple[np.ndarray, np.ndarray, float] | None = None,
) -> Physics:
    """The MuJoCo physics of named textured planes: a plane named ``floor`` gives its texture
    to the physical floor (else ``[world] floor_texture``); the rest are drawn as they are.

    Parameters
    ----------
    config : SimConfig
        ``[world]``, ``[robot]`` and the slip faults (made physical in the wheels).
    world : World
        The camera and the start pose.
    surfaces : sequence of (str, TexturedPlane)
        The scene's planes by name, target frame.
    background : int
        Grey beyond every surface.
    floor_ppm : float
        The floor texture's pixels per metre.
    clutter_wall : tuple, optional
        ``(centre, horizontal axis, width_m)`` of the wall the clutter stands before.
    """
    from hbvs.sim.mujoco_frames import Wheels
    from hbvs.sim.mujoco_scene import build_mujoco_scene
    from hbvs.sim.mujoco_world import Physics

    wc = config.world
    floor = next((plane.texture for name, plane in surfaces if name == "floor"), None)
    planes = tuple(plane for name, plane in surfaces if name != "floor")
    if floor is None and wc.floor_texture != "plain":
        floor = surface_texture(wc.floor_texture, 600, 600, config.scene.texture_seed + 101)
    start, f = world.start, wc.camera_forward_m
    axle = (start.z - f * math.cos(start.phi), -start.x - f * math.sin(start.phi), start.phi)
    model = build_mujoco_scene(
        Scene(planes, background),
        world.camera,
        wc,
        Wheels.of(config.robot.drive(), *slip(config.faults)),
        axle,
        wc.timestep_s,
        floor,
        floor_ppm,
        clutter_wall,
    )
    width = clutter_wall[2] if clutter_wall is not None else 1.0
    return Physics(model, wc, width)


def build_drive(
    config: SimConfig,
    world: World,
    physics: Physics | None,
    events: Sequence[Callable[[Pose, float], Pose]] = (),
) -> Stopping:
    """The simulator's drive: the exact unicycle, or the MuJoCo body when ``physics`` is given
    (its wheels carry the slip faults physically).
    """
    robot = config.robot.drive()
    if physics is None:
        return SimDrive(world, robot, config.robot.whole_steps, events, slip(config.faults))
    from hbvs.sim.mujoco_world import MujocoDrive

    return MujocoDrive(world, physics, robot, config.robot.whole_steps, events)
