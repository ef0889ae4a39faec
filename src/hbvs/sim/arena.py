"""The arena routes are taught and repeated in: four textured walls and a floor.

Arena frame (metres; y down): side walls at ``x = +-W``, the front wall at ``z = F``, the back
wall at ``z = -B``, each ``H`` tall and centred on the camera's height, the floor at their lower
edge (``y = H / 2``). Each surface has its own generated texture (seeded one after another).
Each texture's ``u`` axis is chosen so that a page reads left to right from inside.
"""

from __future__ import annotations

import numpy as np

from hbvs.config.route import ArenaConfig
from hbvs.sim.scene import Scene, TexturedPlane, newspaper_page, photo_texture

Surface = tuple[str, np.ndarray, np.ndarray, np.ndarray, float, float]


def arena_surfaces(arena: ArenaConfig) -> list[Surface]:
    """The arena's surfaces: ``(name, origin, u, v, length_u_m, length_v_m)``, metres."""
    W, F, B, H = arena.half_width_m, arena.front_m, arena.back_m, arena.height_m
    top, floor, down, depth = -H / 2, H / 2, np.array([0.0, 1.0, 0.0]), F + B
    return [
        ("front", np.array([-W, top, F]), np.array([1.0, 0.0, 0.0]), down, 2 * W, H),
        ("right", np.array([W, top, F]), np.array([0.0, 0.0, -1.0]), down, depth, H),
        ("back", np.array([W, top, -B]), np.array([-1.0, 0.0, 0.0]), down, 2 * W, H),
        ("left", np.array([-W, top, -B]), np.array([0.0, 0.0, 1.0]), down, depth, H),
        (
            "floor",
            np.array([-W, floor, F]),
            np.array([1.0, 0.0, 0.0]),
            np.array([0.0, 0.0, -1.0]),
            2 * W,
            depth,
        ),
    ]


def arena_scene(arena: ArenaConfig, background: int = 90) -> Scene:
    """The arena as textured planes (walls in the configured texture, the floor a photo)."""
    planes = []
    ppm = arena.texture_px_per_m
    for k, (name, origin, u, v, lu, lv) in enumerate(arena_surfaces(arena)):
        w_px, h_px = max(32, int(round(lu * ppm))), max(32, int(round(lv * ppm)))
        seed = arena.texture_seed + k
        if name == "floor" or arena.texture == "photo":
            tex = photo_texture(w_px, h_px, seed)
        else:
            tex = newspaper_page(w_px, h_px, seed)
        planes.append(TexturedPlane(tex, (w_px - 1) / lu, origin, u, v))
    return Scene(tuple(planes), background)


def arena_points(arena: ArenaConfig, rng: np.random.Generator) -> np.ndarray:
    """Points spread over the arena's surfaces at ``points_per_m2``, N x 3 metres."""
    out = []
    for _, origin, u, v, lu, lv in arena_surfaces(arena):
        n = max(4, int(round(arena.points_per_m2 * lu * lv)))
        a, b = rng.uniform(0.0, lu, n), rng.uniform(0.0, lv, n)
        out.append(origin + np.outer(a, u) + np.outer(b, v))
    return np.concatenate(out)


def inside(arena: ArenaConfig, x: float, z: float, margin_m: float = 0.0) -> bool:
    """Whether ``(x, z)`` lies inside the arena, ``margin_m`` from every wall."""
    return (
        abs(x) < arena.half_width_m - margin_m
        and -arena.back_m + margin_m < z < arena.front_m - margin_m
    )
