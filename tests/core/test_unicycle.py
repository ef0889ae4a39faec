"""Exact integration of the unicycle (4.3)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hbvs.core.geometry import Pose
from hbvs.core.unicycle import integrate_unicycle


def _euler(pose: Pose, v: float, w: float, dt: float, n: int) -> Pose:
    x, z, phi = pose
    h = dt / n
    for _ in range(n):
        x, z, phi = x - math.sin(phi) * v * h, z + math.cos(phi) * v * h, phi + w * h
    return Pose(x, z, phi)


@pytest.mark.parametrize(("v", "w"), [(0.1, 0.0), (0.1, 1.0), (-0.05, -2.0), (0.0, 0.7)])
def test_exact_arc_matches_fine_euler(v, w):
    start = Pose(0.12, -0.4, math.radians(20))
    exact = integrate_unicycle(start, v, w, 1.0)
    fine = _euler(start, v, w, 1.0, 200_000)
    assert exact.x == pytest.approx(fine.x, abs=1e-6)
    assert exact.z == pytest.approx(fine.z, abs=1e-6)
    assert exact.phi == pytest.approx(math.remainder(fine.phi, 2 * math.pi), abs=1e-9)


def test_forward_motion_follows_the_optical_axis():
    # phi = 0: forward is +z; phi = 90 deg (turned left): forward is -x.
    assert integrate_unicycle(Pose(0, 0, 0), 0.1, 0.0, 1.0) == pytest.approx(Pose(0, 0.1, 0))
    p = integrate_unicycle(Pose(0, 0, math.pi / 2), 0.1, 0.0, 1.0)
    assert (p.x, p.z) == pytest.approx((-0.1, 0.0), abs=1e-15)


def test_heading_is_wrapped():
    p = integrate_unicycle(Pose(0, 0, 3.0), 0.0, 1.0, 1.0)
    assert -math.pi <= p.phi < math.pi
    assert p.phi == pytest.approx(4.0 - 2 * math.pi)


def test_a_full_turn_returns_to_the_start():
    p = integrate_unicycle(Pose(0.1, -0.2, 0.3), 0.05, 2 * math.pi, 1.0)
    assert (p.x, p.z, p.phi) == pytest.approx((0.1, -0.2, 0.3), abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    v=st.floats(-0.2, 0.2),
    w=st.floats(-5, 5),
    dt=st.floats(0.001, 2.0),
    split=st.floats(0.1, 0.9),
)
def test_integration_composes(v, w, dt, split):
    start = Pose(0.1, -0.3, 0.2)
    once = integrate_unicycle(start, v, w, dt)
    twice = integrate_unicycle(integrate_unicycle(start, v, w, dt * split), v, w, dt * (1 - split))
    assert once.x == pytest.approx(twice.x, abs=1e-12)
    assert once.z == pytest.approx(twice.z, abs=1e-12)
    assert math.remainder(once.phi - twice.phi, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
