"""The shipped route shapes: lengths, ends and turns as their pieces say, inside the arena."""

from __future__ import annotations

import math
import typing

import numpy as np
import pytest

from hbvs.config.route import ArenaConfig, RouteConfig
from hbvs.core.errors import ConfigError
from hbvs.route.shapes import SHAPES, shape_path


def test_the_config_offers_exactly_the_shipped_shapes():
    offered = typing.get_args(RouteConfig.model_fields["shape"].annotation)
    assert set(offered) == set(SHAPES)


@pytest.mark.parametrize(
    ("name", "length", "end", "turn_deg"),
    [
        ("straight", 0.9, (0.0, 0.2), 0.0),
        ("l", 0.5 + 0.1 * math.pi + 0.4, (-0.6, 0.0), 90.0),
        ("s", 0.5 + 0.6 * math.radians(50), None, 0.0),
        ("loop", 2 * (1.6 + 0.4 * math.pi), (0.2, -0.7), 720.0),
        ("eight", 4 * 0.3 * math.pi, (0.0, -0.3), 0.0),
    ],
)
def test_each_shape_has_the_length_end_and_turn_of_its_pieces(name, length, end, turn_deg):
    path = shape_path(name)
    assert path.length_m == pytest.approx(length, rel=1e-4)
    if end is not None:
        assert path.xz[-1] == pytest.approx(end, abs=1e-4)
    assert math.degrees(path.poses[-1, 2] - path.poses[0, 2]) == pytest.approx(turn_deg, abs=1e-6)
    steps = np.linalg.norm(np.diff(path.xz, axis=0), axis=1)
    assert steps.max() <= 0.005 + 1e-9


@pytest.mark.parametrize("name", SHAPES)
def test_every_shape_keeps_30_cm_from_the_arena_walls(name):
    arena, path = ArenaConfig(), shape_path(name)
    x, z = path.xz[:, 0], path.xz[:, 1]
    assert np.abs(x).max() <= arena.half_width_m - 0.3 + 1e-9
    assert z.max() <= arena.front_m - 0.3 + 1e-9 and z.min() >= -arena.back_m + 0.3 - 1e-9


def test_the_eight_crosses_itself_and_the_loop_passes_each_place_twice():
    eight = shape_path("eight")
    mid = len(eight.s) // 2
    assert eight.xz[mid] == pytest.approx(eight.xz[0], abs=1e-3)  # the crossing
    loop = shape_path("loop")
    half = int(np.searchsorted(loop.s, loop.length_m / 2))
    assert loop.xz[half] == pytest.approx(loop.xz[0], abs=5e-3)


def test_an_unknown_shape_names_the_shipped_ones():
    with pytest.raises(ConfigError, match="straight, l, s, loop, eight"):
        shape_path("zigzag")
