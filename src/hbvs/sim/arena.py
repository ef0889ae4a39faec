"""The arena routes are taught and repeated in: four textured walls and a floor.

Arena frame (metres; y down): side walls at ``x = +-W``, the front wall at ``z = F``, the back
wall at ``z = -B``, each ``H`` tall and centred on the camera's height, the floor at their lower
edge (``y = H / 2``). Each surface has its own generated texture (seeded one after another).
Each texture's ``u`` axis is chosen so that a page reads left to right from inside.

Two things make it more like a room people live in: posters (``posters_per_wall``: generated
photo-like pictures, or one image file, pasted flat on the walls at seeded places) and a lamp
(``light_m``): each surface point is then lit ``1 - share + share * E / E_mean``, with ``E`` the
irradiance of a point source (``cos(incidence) / distance**2``) and ``E_mean`` its mean over the
walls, so that walls near the lamp are brighter, far walls darker, and each wall has a gradient
(the appearance change of a light moved between teaching and repeating).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from hbvs.config.route import ArenaConfig
from hbvs.sim.scene import Scene, TexturedPlane, load_texture, newspaper_page, photo_texture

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
    """The arena as textured planes (walls in the configured texture, the floor a photo), with
    its posters and its lamp.

    Raises
    ------
    InputError
        ``poster_image`` names a file that cannot be read as an image.
    """
    planes = []
    ppm = arena.texture_px_per_m
    surfaces = arena_surfaces(arena)
    poster = load_texture(Path(arena.poster_image)) if arena.poster_image != "generated" else None
    rng = np.random.default_rng(arena.texture_seed)
    lamp = _Lamp(arena, surfaces) if arena.light_m is not None else None
    for k, (name, origin, u, v, lu, lv) in enumerate(surfaces):
        w_px, h_px = max(32, int(round(lu * ppm))), max(32, int(round(lv * ppm)))
        seed = arena.texture_seed + k
        if name == "floor" or arena.texture == "photo":
            tex = photo_texture(w_px, h_px, seed)
        else:
            tex = newspaper_page(w_px, h_px, seed)
        if name != "floor" and arena.posters_per_wall:
            tex = paste_posters(tex, (w_px - 1) / lu, arena, poster, rng, seed)
        if lamp is not None:
            tex = lamp.light(tex, origin, u, v, (w_px - 1) / lu)
        planes.append(TexturedPlane(tex, (w_px - 1) / lu, origin, u, v))
    return Scene(tuple(planes), background)


def paste_posters(
    texture: np.ndarray,
    ppm: float,
    arena: ArenaConfig,
    poster: np.ndarray | None,
    rng: np.random.Generator,
    seed: int,
) -> np.ndarray:
    """The wall's texture with ``posters_per_wall`` posters pasted at places that do not
    overlap (as many as fit), each ``poster_width_m`` wide; ``poster`` is the image of every
    poster, or ``None`` for a generated photo-like picture each (3:4).
    """
    out = texture.copy()
    h, w = out.shape[:2]
    pw = max(8, int(round(arena.poster_width_m * ppm)))
    aspect = poster.shape[0] / poster.shape[1] if poster is not None else 4.0 / 3.0
    ph = max(8, int(round(pw * aspect)))
    if pw >= w or ph >= h:
        return out  # the wall is too small for a poster
    taken: list[tuple[int, int]] = []
    for n in range(arena.posters_per_wall):
        for _ in range(50):
            x0, y0 = int(rng.integers(0, w - pw)), int(rng.integers(0, h - ph))
            if all(abs(x0 - x) >= pw + 4 or abs(y0 - y) >= ph + 4 for x, y in taken):
                break
        else:
            break  # no room left on this wall
        taken.append((x0, y0))
        image = poster if poster is not None else photo_texture(pw, ph, 1000 * seed + n)
        out[y0 : y0 + ph, x0 : x0 + pw] = cv2.resize(image, (pw, ph), interpolation=cv2.INTER_AREA)
    return out


class _Lamp:
    """The lamp's light on the arena's surfaces (see the module's notes)."""

    #: Texture pixels per shading sample (the light varies slowly).
    STRIDE = 8

    def __init__(self, arena: ArenaConfig, surfaces: list[Surface]) -> None:
        assert arena.light_m is not None
        self.position = np.array(arena.light_m, dtype=float)
        self.share = arena.light_share
        centre = np.array([0.0, 0.0, 0.5 * (arena.front_m - arena.back_m)])
        samples = []
        for name, origin, u, v, lu, lv in surfaces:
            if name == "floor":
                continue  # lit from above it takes the most light: the walls set the mean
            a, b = np.meshgrid(np.linspace(0, lu, 40), np.linspace(0, lv, 20))
            pts = origin + a.reshape(-1, 1) * u + b.reshape(-1, 1) * v
            samples.append(self.irradiance(pts, _inward(origin, u, v, centre)))
        self.centre = centre
        self.mean = float(np.mean(np.concatenate(samples)))

    def irradiance(self, points: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """``cos(incidence) / distance**2`` at each point (N x 3, metres) of a surface."""
        d = self.position - points
        r = np.linalg.norm(d, axis=1)
        return np.clip(d @ normal / r, 0.0, None) / np.maximum(r, 1e-3) ** 2

    def light(
        self, texture: np.ndarray, origin: np.ndarray, u: np.ndarray, v: np.ndarray, ppm: float
    ) -> np.ndarray:
        """The surface's texture as the lamp lights it."""
        h, w = texture.shape[:2]
        cols, rows = np.arange(0, w, self.STRIDE), np.arange(0, h, self.STRIDE)
        a, b = np.meshgrid(cols / ppm, rows / ppm)
        pts = origin + a.reshape(-1, 1) * u + b.reshape(-1, 1) * v
        e = self.irradiance(pts, _inward(origin, u, v, self.centre)).reshape(a.shape)
        factor = (1.0 - self.share) + self.share * e / self.mean
        factor = cv2.resize(factor.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
        return np.clip(texture * factor, 0, 255).astype(np.uint8)


def _inward(origin: np.ndarray, u: np.ndarray, v: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """A surface's unit normal toward the arena's centre."""
    n = np.cross(u, v)
    n = n / np.linalg.norm(n)
    return n if n @ (centre - origin) > 0 else -n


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
