"""The room around the target wall: side walls, a back wall and a floor, each its own texture.

A robot turned away from the target sees these surfaces, which are textured but are not the
target: they give the front end features that must not be mistaken for it. Geometry (target
frame, metres; y points down): the target wall is the front at ``z = d``; side walls at
``x = +-W`` from the back wall (``z = -B``) to the front; all walls span the target wall's
height around the camera's height; the floor lies at their lower edge. The room is convex and
the camera inside it, so no surface hides another.

Each texture's ``u`` axis is chosen so that ``u x v`` points away from the room's inside: a
page reads left to right, not mirrored, from where the robot stands.
"""

from __future__ import annotations

import functools

import numpy as np

from hbvs.config.room import RoomConfig
from hbvs.core.errors import ConfigError
from hbvs.sim.scene import TexturedPlane, newspaper_page, photo_texture
from hbvs.sim.world import Wall


@functools.lru_cache(maxsize=16)
def surface_texture(kind: str, width_px: int, height_px: int, seed: int) -> np.ndarray:
    """A generated texture, read-only (cached: sweeps build the same room many times)."""
    if kind == "newspaper":
        return newspaper_page(width_px, height_px, seed)  # already cached, read-only
    if kind == "photo":
        tex = photo_texture(width_px, height_px, seed)
    else:
        tex = np.full((height_px, width_px), 170, np.uint8)
    tex.setflags(write=False)
    return tex


def room_surfaces(
    room: RoomConfig, wall: Wall
) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray, float, float]]:
    """The room's surfaces: ``(name, origin, u, v, length_u_m, length_v_m)`` each (metres)."""
    W, B, d, H = room.half_width_m, room.back_m, wall.distance_m, wall.height_m
    y_top, y_floor = -H / 2, H / 2
    down, depth = np.array([0.0, 1.0, 0.0]), d + B
    return [
        ("right", np.array([W, y_top, d]), np.array([0.0, 0.0, -1.0]), down, depth, H),
        ("left", np.array([-W, y_top, -B]), np.array([0.0, 0.0, 1.0]), down, depth, H),
        ("back", np.array([W, y_top, -B]), np.array([-1.0, 0.0, 0.0]), down, 2 * W, H),
        (
            "floor",
            np.array([-W, y_floor, d]),
            np.array([1.0, 0.0, 0.0]),
            np.array([0.0, 0.0, -1.0]),
            2 * W,
            depth,
        ),
    ]


def check_room(room: RoomConfig, wall: Wall) -> None:
    """Raise :class:`ConfigError` unless the target wall fits the room's front."""
    if wall.tilt_rad != 0.0:
        raise ConfigError("a room needs a wall facing the target: set scene.wall_tilt_deg = 0")
    if wall.width_m / 2 > room.half_width_m + 1e-9:
        raise ConfigError(
            f"the target wall ({wall.width_m:g} m wide) does not fit between the room's side "
            f"walls: set scene.room.half_width_m >= {wall.width_m / 2:g}"
        )


def room_planes(room: RoomConfig, wall: Wall) -> tuple[TexturedPlane, ...]:
    """The room's textured planes (the target wall itself is not among them)."""
    check_room(room, wall)
    kinds = {
        "right": room.side_texture,
        "left": room.side_texture,
        "back": room.back_texture,
        "floor": room.floor_texture,
    }
    ppm = room.texture_px_per_m
    planes = []
    for k, (name, origin, u, v, lu, lv) in enumerate(room_surfaces(room, wall)):
        w_px, h_px = max(32, int(round(lu * ppm))), max(32, int(round(lv * ppm)))
        tex = surface_texture(kinds[name], w_px, h_px, room.texture_seed + k)
        planes.append(TexturedPlane(tex, (w_px - 1) / lu, origin, u, v))
    return tuple(planes)


def room_points(
    room: RoomConfig, wall: Wall, per_surface: int, rng: np.random.Generator
) -> np.ndarray:
    """Points spread over the room's surfaces (N x 3 metres): where spurious features lie."""
    check_room(room, wall)
    out = []
    for _, origin, u, v, lu, lv in room_surfaces(room, wall):
        a = rng.uniform(0.0, lu, per_surface)
        b = rng.uniform(0.0, lv, per_surface)
        out.append(origin + np.outer(a, u) + np.outer(b, v))
    return np.concatenate(out)
