"""The MuJoCo model of a simulated world: its scene's planes, a floor, clutter, lights, the robot.

Pure construction: an MJCF document and the texture images it names, nothing rendered or run.

Frames: :mod:`hbvs.sim.mujoco_frames`.

The robot (body frame: X ahead, Y left, Z up, origin on the floor below the axle's centre) is
a cylinder on two wheels on hinge joints about ``+Y`` (positive turns roll it forward), each
driven by a velocity actuator, resting also on two frictionless ball casters fore and aft. The
camera looks along the body's ``+X`` (a MuJoCo camera looks along its own ``-Z``, ``+Y`` up).
The robot's geoms are in :data:`ROBOT_GROUP`, which the robot's own camera does not draw.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import cv2
import numpy as np

from hbvs.config.world import WorldConfig
from hbvs.core.camera import Camera
from hbvs.core.errors import ConfigError
from hbvs.sim.mujoco_clutter import add_clutter
from hbvs.sim.mujoco_frames import (
    Wheels,
    camera_quat,
    matte_material,
    mjcf,
    to_mujoco,
    yaw_quat,
)
from hbvs.sim.scene import Scene, TexturedPlane

#: Geom group of the robot's own parts: hidden from its camera, shown in pictures of the scene.
ROBOT_GROUP = 3
#: Side of the main light's shadow map, texels.
SHADOW_TEXELS = 1024
#: Least half side of the floor plane, metres (it reaches a metre beyond the scene's planes;
#: the shadow map spans it).
FLOOR_HALF_M = 6.0
#: The largest picture of the scene (width, height, pixels) besides the camera's image.
PICTURE_SIZE = (1280, 800)
#: Names in the model the world reads back.
ROBOT_BODY, LEFT_WHEEL, RIGHT_WHEEL = "robot", "wheel_left", "wheel_right"
SENSOR_CAMERA, MAIN_LIGHT = "view", "main_light"
#: Wheel torque limit, N m (a little more than the e-puck's steppers give at speed; enough to
#: make a wheel slip on a slippery floor when it starts or stops abruptly).
WHEEL_TORQUE_NM = 0.02
#: Velocity gain of the wheel actuators, N m s/rad: the wheel follows its command within a few
#: milliseconds (the e-puck's steppers track their step rate).
WHEEL_KV = 0.02
#: Inertia the motor and its gears add at each wheel's axle, kg m^2. Without it a wheel (5 g)
#: is so light against its stiff actuator and soft contact that the body rings when a wheel
#: starts (a turn of 0.3 rad/s overshot threefold before settling); with it the body follows
#: the wheels within a few milliseconds, as a geared stepper does.
WHEEL_ARMATURE = 1e-4


@dataclass
class MujocoScene:
    """An MJCF document and the textures it loads (PNG bytes by file name).

    Attributes
    ----------
    xml : str
        The MJCF text.
    assets : dict[str, bytes]
        Files the MJCF names (``MjModel.from_xml_string(xml, assets)``).
    height_m : float
        The camera's height above the floor, metres (the frame map's ``h``).
    """

    xml: str
    assets: dict[str, bytes] = field(default_factory=dict)
    height_m: float = 0.03


def _png(image: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", image)
    if not ok:  # pragma: no cover - OpenCV encodes any 8-bit image
        raise ConfigError("a texture could not be encoded")
    return buf.tobytes()


class _Builder:
    """Accumulates the MJCF tree of one model."""

    def __init__(self, camera: Camera, world: WorldConfig, timestep_s: float) -> None:
        self.world = world
        self.h = world.camera_height_m
        self.root = ET.Element("mujoco", model="hbvs")
        ET.SubElement(self.root, "compiler", angle="radian", autolimits="true")
        ET.SubElement(
            self.root,
            "option",
            timestep=mjcf(timestep_s),
            integrator="implicitfast",
            cone="elliptic",
        )
        visual = ET.SubElement(self.root, "visual")
        # the offscreen buffer holds the camera's image and the scene's pictures
        ET.SubElement(
            visual,
            "global",
            offwidth=str(max(camera.width, PICTURE_SIZE[0])),
            offheight=str(max(camera.height, PICTURE_SIZE[1])),
        )
        # 4x multisampling for the edges (textures are filtered by their mipmaps); on a software
        # OpenGL (Mesa's llvmpipe, what a CPU-only machine has) a 2048-texel shadow map over a
        # 40 m floor made a 640x480 image take twice as long as this one over the scene's floor
        ET.SubElement(visual, "quality", shadowsize=str(SHADOW_TEXELS), offsamples="4")
        amb = mjcf([world.light.ambient] * 3)
        ET.SubElement(visual, "headlight", ambient=amb, diffuse="0 0 0", specular="0 0 0")
        ET.SubElement(visual, "map", znear="0.002", zfar="60")
        self.asset = ET.SubElement(self.root, "asset")
        self.body = ET.SubElement(self.root, "worldbody")
        self.actuator = ET.SubElement(self.root, "actuator")
        self.assets: dict[str, bytes] = {}

    def texture(self, name: str, image: np.ndarray) -> str:
        """A 2-D texture from an 8-bit grey image, and its matte material; the material's name."""
        self.assets[f"{name}.png"] = _png(np.ascontiguousarray(image))
        ET.SubElement(self.asset, "texture", name=name, type="2d", file=f"{name}.png")
        return matte_material(self.asset, name)

    def plane(self, name: str, plane: TexturedPlane) -> None:
        """A textured plane as a one-sided quad facing the side the robot is on."""
        h_px, w_px = plane.texture.shape[:2]
        corners = to_mujoco(plane.corners(), self.h)  # texture pixels (0,0), (w-1,0), ...
        # texture coordinates of the corner pixels' centres (row 0 is the image's top)
        u0, u1 = 0.5 / w_px, (w_px - 0.5) / w_px
        v0, v1 = 0.5 / h_px, (h_px - 0.5) / h_px
        uv = [u0, v0, u1, v0, u1, v1, u0, v1]
        ET.SubElement(
            self.asset,
            "mesh",
            name=name,
            vertex=mjcf(corners),
            texcoord=mjcf(uv),
            # wound so that its normal points against u x v (towards the robot's side)
            face="0 2 1 0 3 2",
            inertia="shell",
        )
        material = self.texture(name, plane.texture)
        ET.SubElement(
            self.body,
            "geom",
            name=name,
            type="mesh",
            mesh=name,
            material=material,
            contype="0",
            conaffinity="0",
            group="0",
        )

    def floor(self, texture: np.ndarray | None, size_m: float, ppm: float) -> None:
        """The floor: a plane at ``Z = 0`` with the configured friction."""
        attrs = {
            "name": "floor",
            "type": "plane",
            "size": mjcf([size_m, size_m, 0.05]),
            "friction": mjcf([self.world.floor_friction, 0.005, 0.0001]),
            "rgba": "0.6 0.6 0.6 1",
        }
        if texture is not None:
            self.assets["floor.png"] = _png(texture)
            ET.SubElement(self.asset, "texture", name="floor", type="2d", file="floor.png")
            reps = 2.0 * size_m * ppm / texture.shape[1]
            matte_material(self.asset, "floor", texrepeat=mjcf([reps, reps]))
            attrs["material"] = "floor"
            attrs.pop("rgba")
        ET.SubElement(self.body, "geom", **attrs)

    def background(self, grey: int) -> None:
        """What lies beyond every surface: a flat, unlit sky of the scene's background grey."""
        rgb = mjcf([grey / 255.0] * 3)
        ET.SubElement(
            self.asset,
            "texture",
            name="sky",
            type="skybox",
            builtin="flat",
            rgb1=rgb,
            rgb2=rgb,
            width="8",
            height="8",
        )

    def light(self) -> None:
        """The main directional light."""
        lc = self.world.light
        az, el = math.radians(lc.azimuth_deg), math.radians(lc.elevation_deg)
        direction = [math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), -math.sin(el)]
        ET.SubElement(
            self.body,
            "light",
            name=MAIN_LIGHT,
            directional="true",
            pos=mjcf([0.0, 0.0, 3.0]),
            dir=mjcf(direction),
            diffuse=mjcf([lc.intensity] * 3),
            specular="0 0 0",
            ambient="0 0 0",
            castshadow="true" if lc.shadows else "false",
        )

    def sensor_camera(self, camera: Camera) -> None:
        """A world camera the renderer places at any pose: the robot's view without the robot."""
        fovy = math.degrees(2.0 * math.atan2(camera.height / 2.0, float(camera.K[1, 1])))
        ET.SubElement(
            self.body,
            "camera",
            name=SENSOR_CAMERA,
            pos=mjcf([0.0, 0.0, self.h]),
            quat=mjcf(camera_quat(0.0)),
            fovy=mjcf(fovy),
        )

    def robot(self, wheels: Wheels, start: tuple[float, float, float]) -> None:
        """The robot at ``start`` = (X, Y, yaw) of its axle's centre, MuJoCo frame."""
        w = self.world
        x, y, yaw = start
        body = ET.SubElement(
            self.body, "body", name=ROBOT_BODY, pos=mjcf([x, y, 0.0]), quat=mjcf(yaw_quat(yaw))
        )
        ET.SubElement(body, "freejoint", name="root")
        clearance = 0.004
        r_mean = 0.5 * (wheels.left_m + wheels.right_m)
        half = 0.5 * w.body_height_m
        wheel_mass = 0.005
        ET.SubElement(
            body,
            "geom",
            name="chassis",
            type="cylinder",
            size=mjcf([w.body_radius_m, half]),
            pos=mjcf([0.0, 0.0, clearance + half]),
            mass=mjcf(max(w.body_mass_kg - 2 * wheel_mass - 0.002, 0.5 * w.body_mass_kg)),
            rgba="0.75 0.8 0.72 1",
            group=str(ROBOT_GROUP),
            contype="0",
            conaffinity="0",
        )
        for name, side, radius in (
            (LEFT_WHEEL, 1.0, wheels.left_m),
            (RIGHT_WHEEL, -1.0, wheels.right_m),
        ):
            wb = ET.SubElement(
                body, "body", name=name, pos=mjcf([0.0, side * wheels.axle_m / 2, radius])
            )
            ET.SubElement(
                wb, "joint", name=name, type="hinge", axis="0 1 0", armature=mjcf(WHEEL_ARMATURE)
            )
            ET.SubElement(
                wb,
                "geom",
                name=name,
                type="cylinder",
                size=mjcf([radius, 0.0015]),
                zaxis="0 1 0",
                mass=mjcf(wheel_mass),
                friction=mjcf([w.floor_friction, 0.005, 0.0001]),
                priority="1",
                condim="3",
                rgba="0.15 0.15 0.15 1",
                group=str(ROBOT_GROUP),
            )
            ET.SubElement(
                self.actuator,
                "velocity",
                name=name,
                joint=name,
                kv=mjcf(WHEEL_KV),
                forcerange=mjcf([-WHEEL_TORQUE_NM, WHEEL_TORQUE_NM]),
            )
        ball = min(0.004, 0.5 * r_mean)
        for sign, label in ((1.0, "front"), (-1.0, "back")):
            ET.SubElement(
                body,
                "geom",
                name=f"caster_{label}",
                type="sphere",
                size=mjcf(ball),
                pos=mjcf([sign * 0.7 * w.body_radius_m, 0.0, ball]),
                mass="0.001",
                friction="0 0 0",
                condim="1",
                priority="2",
                rgba="0.9 0.9 0.9 1",
                group=str(ROBOT_GROUP),
            )
        ET.SubElement(
            body,
            "camera",
            name="eye",
            pos=mjcf([w.camera_forward_m, 0.0, self.h]),
            xyaxes="0 -1 0 0 0 1",
        )

    def done(self) -> str:
        ET.indent(self.root)
        return ET.tostring(self.root, encoding="unicode")


def build_mujoco_scene(
    scene: Scene,
    camera: Camera,
    world: WorldConfig,
    wheels: Wheels,
    start: tuple[float, float, float],
    timestep_s: float,
    floor: np.ndarray | None = None,
    floor_ppm: float = 600.0,
    wall: tuple[np.ndarray, np.ndarray, float] | None = None,
) -> MujocoScene:
    """The MJCF of a world: ``scene``'s planes, the floor, the lights, clutter, the robot.

    Parameters
    ----------
    scene : Scene
        Textured planes (target frame) and the background grey.
    camera : Camera
        The robot's camera (ideal intrinsics: square pixels, centred principal point).
    world : WorldConfig
        Engine settings: floor friction, lights, clutter, the body's size and mass.
    wheels : Wheels
        The physical wheels.
    start : tuple of float
        ``(X, Y, yaw)`` of the robot's axle centre, MuJoCo frame (metres, radians).
    timestep_s : float
        Physics step, seconds.
    floor : numpy.ndarray, optional
        The floor's 8-bit grey texture (repeated), or plain grey.
    floor_ppm : float
        The floor texture's pixels per metre.
    wall : tuple, optional
        ``(centre, horizontal axis, width_m)`` of the target wall (target frame): where the
        clutter stands. Without it, no clutter.
    """
    b = _Builder(camera, world, timestep_s)
    b.background(scene.background)
    b.light()
    for k, plane in enumerate(scene.planes):
        b.plane(f"plane{k}", plane)
    reach = max(
        (float(np.abs(to_mujoco(pl.corners(), 0.0)[:, :2]).max()) for pl in scene.planes),
        default=0.0,
    )
    b.floor(floor, max(FLOOR_HALF_M, reach + 1.0), floor_ppm)
    if wall is not None:
        add_clutter(b.asset, b.body, world, b.h, *wall)
    b.sensor_camera(camera)
    b.robot(wheels, start)
    return MujocoScene(b.done(), b.assets, world.camera_height_m)
