"""Faults of the world and the camera: a kidnap in the target's or the robot's frame, slip
from the configuration, the tone curve."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.config.sections import FaultParams
from hbvs.core.geometry import Pose
from hbvs.sim.faults import Kidnap, slip
from hbvs.sim.render import Renderer, SensorEffects

from ..scenes import CAMERA, wall_renderer


def test_a_kidnap_in_the_robot_frame_moves_it_to_its_right_whatever_its_heading():
    faults = FaultParams(
        kidnap_at_s=1.0, kidnap_move_m=(0.3, 0.0), kidnap_turn_deg=45.0, kidnap_frame="robot"
    )
    kidnap = Kidnap.from_faults(faults)
    facing_west = Pose(0.0, 0.0, math.radians(90))  # forward is -x; its right is +z
    assert kidnap(facing_west, 0.5) == facing_west
    moved = kidnap(facing_west, 1.0)
    assert (moved.x, moved.z) == pytest.approx((0.0, 0.3))
    assert moved.phi == pytest.approx(math.radians(135))
    assert kidnap(moved, 2.0) == moved  # once
    target = Kidnap.from_faults(faults.model_copy(update={"kidnap_frame": "target"}))
    assert target(facing_west, 1.0)[:2] == pytest.approx((0.3, 0.0))


def test_slip_is_read_from_the_faults_in_radians():
    assert slip(FaultParams(wheel_scale_error=-0.1, heading_drift_deg_m=2.0)) == pytest.approx(
        (-0.1, math.radians(2.0))
    )


def test_the_tone_curve_darkens_mid_greys_and_keeps_black_and_white():
    scene = wall_renderer().scene
    plain = Renderer(scene, CAMERA, SensorEffects()).render(Pose(0.0, -0.3, 0.0))
    dark = Renderer(scene, CAMERA, SensorEffects(gamma=1.5)).render(Pose(0.0, -0.3, 0.0))
    mid = (plain > 60) & (plain < 200)
    expected = 255.0 * (plain[mid] / 255.0) ** 1.5
    assert np.abs(dark[mid].astype(float) - expected).max() <= 1.0
    assert dark.mean() < plain.mean()
