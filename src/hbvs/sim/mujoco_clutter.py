"""Clutter of the MuJoCo world: things that stand off the target wall's plane.

Pillars and boxes stand on the floor in a band before the wall, at seeded places, each with a
random-dot texture whose features do not fit the wall's homography; the occluder is a panel
(a mocap body, moved by :class:`~hbvs.sim.mujoco_world.Physics`) that slides to and fro across
the band. Frames: :mod:`hbvs.sim.mujoco_frames`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from hbvs.config.world import WorldConfig
from hbvs.sim.mujoco_frames import matte_material, mjcf, to_mujoco

#: Name of the sliding occluder's body.
OCCLUDER = "occluder"


def add_clutter(
    asset: ET.Element,
    worldbody: ET.Element,
    world: WorldConfig,
    height_m: float,
    wall_centre: np.ndarray,
    wall_axis: np.ndarray,
    wall_width_m: float,
) -> None:
    """Pillars and boxes in the band before the wall, and the sliding occluder, into the
    MJCF ``asset`` and ``worldbody`` elements (``height_m``: the camera above the floor).
    """
    cc = world.clutter
    rng = np.random.default_rng(cc.seed)
    near, far = cc.band_m
    # the wall's normal in the x-z plane, towards the robot's side (target frame)
    toward = np.array([-wall_axis[2], 0.0, wall_axis[0]])
    toward = toward if toward[2] < 0 else -toward

    def place(extent_m: float) -> np.ndarray:
        along = rng.uniform(-0.5, 0.5) * (wall_width_m - 2 * extent_m)
        out = rng.uniform(near, far)
        p = wall_centre + along * wall_axis + out * toward
        return to_mujoco(p, height_m)

    for k in range(cc.pillars):
        radius = float(rng.uniform(0.008, 0.02))
        tall = float(rng.uniform(0.12, 0.3))
        p = place(radius)
        _dots(asset, f"pillar{k}", rng)
        ET.SubElement(
            worldbody,
            "geom",
            name=f"pillar{k}",
            type="cylinder",
            size=mjcf([radius, tall / 2]),
            pos=mjcf([p[0], p[1], tall / 2]),
            material=f"pillar{k}",
        )
    for k in range(cc.boxes):
        half = float(rng.uniform(0.01, 0.03))
        p = place(half)
        _dots(asset, f"box{k}", rng)
        ET.SubElement(
            worldbody,
            "geom",
            name=f"box{k}",
            type="box",
            size=mjcf([half, half, half]),
            pos=mjcf([p[0], p[1], half]),
            euler=mjcf([0.0, 0.0, rng.uniform(0, math.pi)]),
            material=f"box{k}",
        )
    if cc.occluder:
        p = to_mujoco(wall_centre + 0.5 * (near + far) * toward, height_m)
        _dots(asset, OCCLUDER, rng)
        occ = ET.SubElement(
            worldbody, "body", name=OCCLUDER, mocap="true", pos=mjcf([p[0], p[1], 0.2])
        )
        ET.SubElement(
            occ,
            "geom",
            type="box",
            size=mjcf([0.004, 0.05, 0.2]),
            material=OCCLUDER,
            contype="0",
            conaffinity="0",
        )


def _dots(asset: ET.Element, name: str, rng: np.random.Generator) -> None:
    """A random-dot cube texture and its material (features off the wall's plane)."""
    g1 = float(rng.uniform(0.15, 0.45))
    g2 = float(rng.uniform(0.6, 0.95))
    ET.SubElement(
        asset,
        "texture",
        name=name,
        type="cube",
        builtin="flat",
        mark="random",
        random="0.25",
        rgb1=mjcf([g1] * 3),
        markrgb=mjcf([g2] * 3),
        width="64",
        height="64",
    )
    matte_material(asset, name)
