"""The MuJoCo world: the robot as a physical body, its camera rendered by OpenGL.

:class:`Physics` owns the model and its state and steps them; :class:`MujocoDrive` is the
simulator's drive on it (the same interface as :class:`~hbvs.sim.world.SimDrive`): it sets the
wheels' velocity actuators, steps the physics for the loop period, moves the shared
:class:`~hbvs.sim.world.World`'s pose to where the body truly went, and returns the wheel
odometry read from the joints; :class:`MujocoRenderer` draws the camera's image at a pose (the
same interface as :class:`~hbvs.sim.render.Renderer`). Frames: :mod:`hbvs.sim.mujoco_scene`.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable, Sequence

import cv2
import numpy as np

from hbvs.config.world import WorldConfig
from hbvs.core.camera import Camera
from hbvs.core.geometry import Pose, quaternion_yaw, wrap_angle
from hbvs.core.lifetime import Stopping
from hbvs.robot.diffdrive import DiffDrive
from hbvs.sim.gl import load_mujoco, open_renderer
from hbvs.sim.mujoco_clutter import OCCLUDER
from hbvs.sim.mujoco_frames import camera_quat, to_mujoco, yaw_quat
from hbvs.sim.mujoco_scene import (
    LEFT_WHEEL,
    MAIN_LIGHT,
    RIGHT_WHEEL,
    ROBOT_BODY,
    ROBOT_GROUP,
    SENSOR_CAMERA,
    MujocoScene,
)
from hbvs.sim.render import SensorEffects, distortion_maps, sensor_image
from hbvs.sim.world import World


def breathing(t: float, low: float, period_s: float) -> float:
    """The light's share of its intensity at time ``t`` (s): 1 at ``t = 0``, down to ``low``
    half a ``period_s`` later, smoothly (a raised cosine).
    """
    return low + (1.0 - low) * 0.5 * (1.0 + math.cos(2.0 * math.pi * t / period_s))


def occluder_offset(t: float, amplitude_m: float, period_s: float) -> float:
    """Where the sliding occluder is along the wall at time ``t``: ``amplitude sin(2 pi t / T)``
    metres (target frame x, so it starts in the middle of the wall, moving right).
    """
    return amplitude_m * math.sin(2.0 * math.pi * t / period_s)


class Physics:
    """A MuJoCo model of the world and its state, in the target frame's terms.

    Parameters
    ----------
    scene : MujocoScene
        The MJCF and its textures.
    world : WorldConfig
        Lights and clutter (which move with time) and the camera's mount.
    wall_width_m : float
        The target wall's width: how far the occluder slides.

    Attributes
    ----------
    mujoco : module
        The ``mujoco`` package, imported with an offscreen backend (:mod:`hbvs.sim.gl`).
    model, data : mujoco.MjModel, mujoco.MjData
        The compiled model and its state.
    """

    def __init__(self, scene: MujocoScene, world: WorldConfig, wall_width_m: float = 1.0) -> None:
        mujoco = self.mujoco = load_mujoco()
        self.model = mujoco.MjModel.from_xml_string(scene.xml, scene.assets)
        self.data = mujoco.MjData(self.model)
        self.height_m = scene.height_m
        self.config = world
        self.forward_m = world.camera_forward_m
        m = self.model
        self._body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, ROBOT_BODY)
        self._qpos = int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "root")])
        self._qvel = int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "root")])
        self._wheels = [
            int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)])
            for n in (LEFT_WHEEL, RIGHT_WHEEL)
        ]
        self._act = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in (LEFT_WHEEL, RIGHT_WHEEL)
        ]
        self._light = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_LIGHT, MAIN_LIGHT)
        self._light_diffuse = m.light_diffuse[self._light].copy()
        occ = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, OCCLUDER)
        self._mocap = int(m.body_mocapid[occ]) if occ >= 0 else -1
        self._occ_home = self.data.mocap_pos[self._mocap].copy() if self._mocap >= 0 else None
        self._occ_amp = 0.35 * wall_width_m
        self.camera_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, SENSOR_CAMERA)
        mujoco.mj_forward(m, self.data)
        self._animate()

    @property
    def time(self) -> float:
        """Simulated time, seconds."""
        return float(self.data.time)

    def camera_pose(self) -> Pose:
        """The camera's true pose ``(x, z, phi)`` in the target frame."""
        q = self.data.qpos[self._qpos : self._qpos + 7]
        w, x, y, z = q[3:7]
        yaw = quaternion_yaw(w, x, y, z)
        X = q[0] + self.forward_m * math.cos(yaw)
        Y = q[1] + self.forward_m * math.sin(yaw)
        return Pose(float(-Y), float(X), float(wrap_angle(yaw)))

    def place(self, pose: Pose) -> None:
        """Put the robot, at rest, where its camera has ``pose`` (target frame)."""
        q = self.data.qpos
        X, Y = (
            pose.z - self.forward_m * math.cos(pose.phi),
            -pose.x - self.forward_m * math.sin(pose.phi),
        )
        q[self._qpos : self._qpos + 3] = (X, Y, q[self._qpos + 2])
        q[self._qpos + 3 : self._qpos + 7] = yaw_quat(pose.phi)
        self.data.qvel[self._qvel : self._qvel + 6] = 0.0
        self.mujoco.mj_forward(self.model, self.data)

    def body_position(self) -> np.ndarray:
        """The robot body's origin (below the axle's centre), MuJoCo frame, metres."""
        return self.data.xpos[self._body].copy()

    def wheel_angles(self) -> tuple[float, float]:
        """The wheels' joint angles ``(left, right)``, radians (forward positive)."""
        return float(self.data.qpos[self._wheels[0]]), float(self.data.qpos[self._wheels[1]])

    def set_wheels(self, left_rad_s: float, right_rad_s: float) -> None:
        """Command the wheels' angular speeds, rad/s."""
        self.data.ctrl[self._act[0]] = left_rad_s
        self.data.ctrl[self._act[1]] = right_rad_s

    def advance(self, dt: float) -> None:
        """Step the physics for ``dt`` seconds (whole steps of at most the model's time step;
        the lights and the occluder follow the time at each).
        """
        if dt <= 0:
            return
        n = max(1, math.ceil(dt / self.config.timestep_s - 1e-9))
        self.model.opt.timestep = dt / n
        for _ in range(n):
            self.mujoco.mj_step(self.model, self.data)
            self._animate()

    def _animate(self) -> None:
        """The breathing light and the sliding occluder at the physics time."""
        t = self.time
        lc = self.config.light
        if lc.flicker_low < 1.0:
            share = breathing(t, lc.flicker_low, lc.flicker_period_s)
            self.model.light_diffuse[self._light] = self._light_diffuse * share
        if self._mocap >= 0 and self._occ_home is not None:
            dx = occluder_offset(t, self._occ_amp, self.config.clutter.occluder_period_s)
            self.data.mocap_pos[self._mocap] = self._occ_home + np.array([0.0, -dx, 0.0])


class MujocoDrive(Stopping):
    """The simulator's drive on the physics: wheel speeds in, the body's true motion out.

    Parameters
    ----------
    world : World
        The shared world: its pose and time are moved to the body's after each step.
    physics : Physics
        The model it drives.
    robot : DiffDrive
        Wheel geometry and limits as configured (the odometry's belief; the physical wheels
        may differ, :class:`~hbvs.sim.mujoco_scene.Wheels`).
    whole_steps : bool
        Send each wheel a whole number of motor steps a second (the e-puck's ``D`` command).
    events : sequence of callable
        World events (a kidnap): ``event(pose, t) -> pose``; a changed pose carries the body.
    """

    def __init__(
        self,
        world: World,
        physics: Physics,
        robot: DiffDrive,
        whole_steps: bool = False,
        events: Sequence[Callable[[Pose, float], Pose]] = (),
    ) -> None:
        self.world = world
        self.physics = physics
        self.robot = robot
        self.whole_steps = whole_steps
        self.events = tuple(events)
        self.steps = 0
        self.stopped = True
        self.world.pose = physics.camera_pose()
        self.world.t = physics.time

    def limit(self, v: float, w: float) -> tuple[float, float]:
        """The command the wheels can carry out (curvature kept)."""
        return self.robot.limit(v, w)

    def apply(self, v: float, w: float, dt: float) -> tuple[float, float]:
        """Drive at ``(v, w)`` for ``dt`` seconds of physics; returns the wheel odometry over
        the step (body velocity from the joints' turn, with the configured wheels).
        """
        for event in self.events:
            moved = event(self.world.pose, self.steps * dt)
            if moved != self.world.pose:
                self.physics.place(moved)
                self.world.pose = moved
        self.steps += 1
        v, w = self.robot.limit(v, w)
        left, right = self.robot.to_steps(v, w)
        if self.whole_steps:
            left, right = round(left), round(right)
        per_step = 2.0 * math.pi / self.robot.steps_per_rev  # wheel radians a motor step
        self.physics.set_wheels(left * per_step, right * per_step)
        before = self.physics.wheel_angles()
        self.physics.advance(dt)
        after = self.physics.wheel_angles()
        self.world.pose = self.physics.camera_pose()
        self.world.t = self.physics.time
        self.stopped = v == 0.0 and w == 0.0
        if dt <= 0:
            return 0.0, 0.0
        r, a = self.robot.wheel_radius_m, self.robot.axle_m
        dl, dr = (r * (b1 - b0) / dt for b0, b1 in zip(before, after, strict=True))
        return 0.5 * (dl + dr), (dr - dl) / a

    def stop(self) -> None:
        """Stop the wheels (the body comes to rest within a few milliseconds of physics)."""
        self.physics.set_wheels(0.0, 0.0)
        self.stopped = True

    def truth(self) -> Pose:
        """The camera's true pose, for the log."""
        return self.world.pose


class MujocoRenderer:
    """The camera's images, rendered by MuJoCo at any pose (the robot's own body hidden).

    Parameters
    ----------
    physics : Physics
        The model; the image shows its state now (lights, the occluder, the robot's shadow).
    camera : Camera
        The camera: ideal intrinsics rendered exactly, its distortion applied afterwards.
    effects : SensorEffects
        Blur, exposure and noise (as the kinematic renderer applies them).
    rng : numpy.random.Generator
        Source of the sensor noise.
    """

    def __init__(
        self,
        physics: Physics,
        camera: Camera,
        effects: SensorEffects | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.physics = physics
        self.camera = camera
        self.effects = effects or SensorEffects()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        mujoco = load_mujoco()
        self._gl = open_renderer(physics.model, camera.height, camera.width)
        self._option = mujoco.MjvOption()
        self._option.geomgroup[ROBOT_GROUP] = 0
        self._maps = distortion_maps(camera) if camera.has_distortion else None
        self._finalizer = weakref.finalize(self, self._gl.close)

    def ideal(self, pose: Pose) -> np.ndarray:
        """The noise-free image at ``pose`` (float32 grey levels)."""
        p = self.physics
        m, d = p.model, p.data
        m.cam_pos[p.camera_id] = to_mujoco(np.array([pose.x, 0.0, pose.z]), p.height_m)
        m.cam_quat[p.camera_id] = camera_quat(pose.phi)
        p.mujoco.mj_camlight(m, d)
        self._gl.update_scene(d, camera=p.camera_id, scene_option=self._option)
        rgb = self._gl.render()
        return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)

    def render(
        self,
        pose: Pose,
        effects: SensorEffects | None = None,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """The camera's 8-bit grey image at ``pose``, sensor effects applied."""
        fx = self.effects if effects is None else effects
        return sensor_image(self.ideal(pose), fx, self.rng if rng is None else rng, self._maps)

    def picture(self, width: int = 960, height: int = 600, robot: bool = True) -> np.ndarray:
        """An RGB overview of the scene from above and behind the robot (for docs, videos)."""
        mujoco = load_mujoco()
        p = self.physics
        gl = (
            open_renderer(p.model, height, width)
            if (width, height)
            != (
                self.camera.width,
                self.camera.height,
            )
            else self._gl
        )
        try:
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            body = p.body_position()
            cam.lookat[:] = (0.5 * (body[0] + 0.5), 0.5 * body[1], 0.08)
            cam.distance, cam.azimuth, cam.elevation = 1.2, 25.0, -30.0
            option = mujoco.MjvOption()
            option.geomgroup[ROBOT_GROUP] = 1 if robot else 0
            gl.update_scene(p.data, camera=cam, scene_option=option)
            return gl.render().copy()
        finally:
            if gl is not self._gl:
                gl.close()

    def close(self) -> None:
        """Release the OpenGL context."""
        self._finalizer()
