"""The route arena: its surfaces, posters pasted on its walls, a lamp that lights it unevenly."""

from __future__ import annotations

import numpy as np
import pytest

from hbvs.config.route import ArenaConfig
from hbvs.core.errors import InputError
from hbvs.sim.arena import arena_scene, arena_surfaces

from ..support import ROOT

PHOTO = ROOT / "tests" / "data" / "oxford_graffiti" / "img1.png"


def _walls(scene):
    return [p.texture for p in scene.planes[:4]]


def test_posters_are_pasted_on_each_wall_and_nowhere_else():
    plain = arena_scene(ArenaConfig())
    posters = arena_scene(ArenaConfig(posters_per_wall=3, poster_width_m=0.25))
    ppm = ArenaConfig().texture_px_per_m
    for a, b in zip(_walls(plain), _walls(posters), strict=True):
        changed = np.mean(a != b)
        # three posters of 0.25 x 0.33 m on walls of 0.8 m x 2 to 2.2 m: 10 to 16 % of a wall
        assert 0.05 < changed < 0.2, changed
    assert np.array_equal(plain.planes[4].texture, posters.planes[4].texture)  # the floor
    assert posters.planes[0].ppm == pytest.approx((round(2.0 * ppm) - 1) / 2.0)


def test_a_photo_can_be_the_poster_and_a_bad_file_is_one_line(tmp_path):
    scene = arena_scene(ArenaConfig(posters_per_wall=1, poster_image=str(PHOTO)))
    assert len(scene.planes) == 5
    bad = tmp_path / "poster.png"
    bad.write_bytes(b"not an image")
    with pytest.raises(InputError, match=r"poster\.png"):
        arena_scene(ArenaConfig(posters_per_wall=1, poster_image=str(bad)))


def test_a_lamp_brightens_the_near_walls_and_darkens_the_far_ones():
    """A lamp 0.2 m above the walls toward the front-right corner: the front and right walls
    brighter than when lit evenly, the back and left darker; a wall brighter toward it."""
    arena = ArenaConfig()
    even = arena_scene(arena)
    lit = arena_scene(arena.model_copy(update={"light_m": (0.3, -0.6, 0.2), "light_share": 0.5}))
    names = [s[0] for s in arena_surfaces(arena)]

    def gain(a, b):  # on darker pixels, which the light cannot saturate
        a, b = a.astype(float), b.astype(float)
        dark = (a > 20) & (a < 100)
        return float(np.median(b[dark] / a[dark]))

    ratio = {
        n: gain(a.texture, b.texture)
        for n, a, b in zip(names, even.planes, lit.planes, strict=True)
    }
    assert ratio["front"] > 1.0 and ratio["right"] > 1.0, ratio
    assert ratio["back"] < 1.0 and ratio["left"] < 1.0, ratio
    # the front wall runs from x = -W (column 0) to +W: brighter on the right, near the lamp
    front_even, front_lit = even.planes[0].texture, lit.planes[0].texture
    assert gain(front_even[:, -300:], front_lit[:, -300:]) > 1.3 * gain(
        front_even[:, :300], front_lit[:, :300]
    )
