"""The simulated world's engine (``[world]``): today's kinematic renderer, or MuJoCo physics.

With ``engine = "mujoco"`` the robot is a physical body (a cylinder on two wheels driven by
velocity actuators, on a caster, on a floor with friction) and the camera image is rendered by
MuJoCo's OpenGL renderer under the configured lights, with clutter that stands off the wall's
plane. The scene's planes (the target wall, the room, a route's arena) are the same as the
kinematic world's; what the engine adds is listed here.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from hbvs.config.room import ROOM_TEXTURES
from hbvs.core.params import Params

#: The engines ``[world] engine`` accepts.
ENGINES = ("kinematic", "mujoco")


class LightConfig(Params):
    """The scene's main light (a directional light) and the ambient light.

    The grey a surface shows is its texture times ``ambient + intensity * cos(incidence)``
    (no specular highlight); the defaults light the target wall at about its texture's own grey.
    """

    intensity: float = Field(0.85, ge=0, le=2, description="diffuse strength of the main light")
    ambient: float = Field(0.4, ge=0, le=2, description="ambient light on every surface")
    azimuth_deg: float = Field(
        0.0,
        ge=-180,
        le=180,
        description="where the light shines toward, seen from above: 0 along the target's "
        "optical axis (onto the wall), positive to the left",
    )
    elevation_deg: float = Field(
        45.0, gt=0, le=90, description="how steeply the light falls, degrees below horizontal"
    )
    flicker_low: float = Field(
        1.0,
        gt=0,
        le=1,
        description="the main light breathes between this fraction of its intensity and all of "
        "it (1: steady; 0.45 for 45-100%)",
    )
    flicker_period_s: float = Field(6.0, gt=0, le=3600, description="one breath of the light, s")
    shadows: bool = Field(True, description="the main light casts shadows")


class ClutterConfig(Params):
    """Things that stand off the wall's plane: their features do not fit its homography.

    Pillars and boxes stand on the floor in a band in front of the target wall (seeded
    positions), each with a random-dot texture; the occluder is a panel that slides to and fro
    across the band, hiding part of the wall from time to time.
    """

    pillars: int = Field(0, ge=0, le=50, description="vertical textured cylinders before the wall")
    boxes: int = Field(0, ge=0, le=50, description="textured boxes on the floor before the wall")
    band_m: tuple[float, float] = Field(
        (0.05, 0.2),
        description="the clutter stands this far (nearest, farthest) in front of the wall, metres",
    )
    occluder: bool = Field(False, description="a panel that slides across in front of the wall")
    occluder_period_s: float = Field(
        12.0, gt=0, le=3600, description="one sweep of the occluder there and back, s"
    )
    seed: int = Field(0, ge=0, le=2**32 - 1, description="seed of the clutter's places and looks")

    @model_validator(mode="after")
    def _band(self) -> ClutterConfig:
        near, far = self.band_m
        if not 0.0 < near < far <= 5.0:
            raise ValueError("band_m must be (near, far) with 0 < near < far <= 5 metres")
        return self


class WorldConfig(Params):
    """Which engine simulates the world, and what the physical one is made of.

    The robot body's defaults are the e-puck's: 70 mm across, about 50 mm tall, 150 g (the
    battery and the board), its wheels from ``[robot]``. The camera sits ``camera_height_m``
    above the floor, ``camera_forward_m`` ahead of the wheel axle's centre (0: over the axle,
    as the kinematic world and the controllers' model have it).
    """

    engine: Literal["kinematic", "mujoco"] = Field(
        "kinematic", description="kinematic (exact unicycle, plane renderer) or mujoco (physics)"
    )
    floor_friction: float = Field(
        1.0, gt=0, le=5, description="sliding friction between the wheels and the floor"
    )
    timestep_s: float = Field(
        0.002, ge=0.0002, le=0.01, description="physics time step (MuJoCo), seconds"
    )
    camera_height_m: float = Field(
        0.03, gt=0.005, le=2, description="camera centre above the floor, metres"
    )
    camera_forward_m: float = Field(
        0.0, ge=0, le=0.5, description="camera ahead of the wheel axle's centre, metres"
    )
    body_mass_kg: float = Field(0.15, gt=0.01, le=100, description="the robot's mass, kg")
    body_radius_m: float = Field(0.035, gt=0.01, le=2, description="the robot body's radius")
    body_height_m: float = Field(0.045, gt=0.005, le=2, description="the robot body's height")
    floor_texture: str = Field(
        "plain", description="the floor's look (no room): newspaper, photo or plain"
    )
    light: LightConfig = LightConfig()
    clutter: ClutterConfig = ClutterConfig()

    @model_validator(mode="after")
    def _fits(self) -> WorldConfig:
        if self.floor_texture not in ROOM_TEXTURES:
            raise ValueError(f"floor_texture must be one of {', '.join(ROOM_TEXTURES)}")
        if self.camera_forward_m > self.body_radius_m:
            raise ValueError("camera_forward_m must be within the body (at most body_radius_m)")
        return self
