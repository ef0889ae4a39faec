"""The MuJoCo world: the body moves as its wheels say on a grippy floor, slips on a slippery
one, and its camera sees what the kinematic renderer draws.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.core.geometry import Pose
from hbvs.sim.build import build_camera, build_drive, build_physics, build_scene, make_wall
from hbvs.sim.faults import Kidnap
from hbvs.sim.mujoco_world import MujocoRenderer, breathing, occluder_offset
from hbvs.sim.render import Renderer
from hbvs.sim.world import World

BEHIND = Pose(0.0, -0.3, 0.0)


def _world(start=BEHIND, events=(), **world):
    config = resolve_config(overrides={"world": {"engine": "mujoco", **world}})
    w = World(build_camera(config), make_wall(config.scene), start)
    physics = build_physics(config, w)
    drive = build_drive(config, w, physics, events)
    return config, w, physics, drive


def _drive_for(drive, v, w, seconds, dt=0.1):
    odo = [0.0, 0.0]
    for _ in range(round(seconds / dt)):
        ov, ow = drive.apply(v, w, dt)
        odo[0] += ov * dt
        odo[1] += ow * dt
    for _ in range(3):  # come to rest
        ov, ow = drive.apply(0.0, 0.0, dt)
        odo[0] += ov * dt
        odo[1] += ow * dt
    return odo


def _moved(a: Pose, b: Pose) -> tuple[float, float]:
    return math.hypot(b.x - a.x, b.z - a.z), b.phi - a.phi


def test_a_straight_second_at_5_cm_s_moves_50_mm():
    _, world, _, drive = _world()
    before = world.pose
    odo = _drive_for(drive, 0.05, 0.0, 1.0)
    dist, turn = _moved(before, world.pose)
    assert dist == pytest.approx(0.050, rel=0.03)
    assert abs(turn) < math.radians(0.1)
    assert world.pose.z > before.z  # ahead is +z at heading 0
    assert odo[0] == pytest.approx(0.050, rel=0.01)  # the joints say what the wheels did


def test_a_second_spinning_at_1_rad_s_turns_1_rad():
    _, world, _, drive = _world()
    before = world.pose
    odo = _drive_for(drive, 0.0, 1.0, 1.0)
    dist, turn = _moved(before, world.pose)
    assert turn == pytest.approx(1.0, rel=0.03)  # positive: to the left, as the model has it
    assert dist < 1e-3  # on the spot: the camera sits over the axle
    assert odo[1] == pytest.approx(1.0, rel=0.02)


def test_on_a_slippery_floor_the_body_turns_less_than_its_wheels():
    slips = {}
    for mu in (1.0, 0.2):
        _, world, _, drive = _world(floor_friction=mu)
        before = world.pose
        odo = _drive_for(drive, 0.0, 1.0, 1.0)
        _, turn = _moved(before, world.pose)
        slips[mu] = 1.0 - turn / odo[1]
    assert slips[1.0] < 0.01
    assert slips[0.2] > 0.02
    assert slips[0.2] > 3 * slips[1.0]


def test_no_command_leaves_the_wheel_limits_and_stop_stops():
    config, world, physics, drive = _world()
    robot = config.robot.drive()
    for v, w in ((10.0, 0.0), (0.0, -50.0), (1e9, 1e9), (float("nan"), 1.0)):
        ov, ow = drive.apply(v, w, 0.1)
        left, right = robot.to_steps(ov, ow)
        assert max(abs(left), abs(right)) <= robot.max_steps_per_s * 1.001
        assert math.isfinite(ov) and math.isfinite(ow)
    drive.apply(0.1, 0.0, 0.1)
    drive.stop()
    physics.advance(0.05)  # the wheels brake within milliseconds
    at_rest = world.pose = physics.camera_pose()
    physics.advance(1.0)
    dist, turn = _moved(at_rest, physics.camera_pose())
    assert dist < 1e-4 and abs(turn) < 1e-4


def test_a_kidnap_carries_the_body():
    kidnap = Kidnap(0.25, (0.05, 0.02), 10.0)
    _, world, physics, drive = _world(events=[kidnap])
    for _ in range(5):
        drive.apply(0.0, 0.0, 0.1)
    assert world.pose.x == pytest.approx(0.05, abs=1e-3)
    assert world.pose.z == pytest.approx(-0.28, abs=1e-3)
    assert math.degrees(world.pose.phi) == pytest.approx(10.0, abs=0.1)
    assert physics.camera_pose() == world.pose


def _corner_error(a: np.ndarray, b: np.ndarray) -> float:
    """Largest corner shift (px) of the homography fitted between two images of a plane."""
    sift = cv2.SIFT_create()
    ka, da = sift.detectAndCompute(a, None)
    kb, db = sift.detectAndCompute(b, None)
    pairs = cv2.BFMatcher().knnMatch(da, db, k=2)
    good = [m for m, n in pairs if m.distance < 0.7 * n.distance]
    pa = np.float32([ka[m.queryIdx].pt for m in good])
    pb = np.float32([kb[m.trainIdx].pt for m in good])
    H, _ = cv2.findHomography(pa, pb, cv2.USAC_MAGSAC, 1.0)
    h, w = a.shape
    corners = np.float32([[0, 0], [w - 1, 0], [w - 1, h / 2], [0, h / 2]]).reshape(-1, 1, 2)
    moved = cv2.perspectiveTransform(corners, H)
    return float(np.max(np.linalg.norm(moved - corners, axis=2)))


@pytest.mark.parametrize("pose", [Pose(0.0, 0.0, 0.0), Pose(0.12, -0.4, math.radians(20))])
def test_the_camera_sees_what_the_kinematic_renderer_draws(pose):
    config, world, physics, _ = _world(start=pose)
    mj = MujocoRenderer(physics, world.camera).render(pose)
    kin = Renderer(build_scene(config).scene, world.camera).render(pose)
    assert mj.shape == kin.shape == (480, 640)
    # the same wall, in the same place, not mirrored: the fit between them is the identity
    assert _corner_error(kin, mj) < 0.5
    # and lit to about the texture's own grey on the wall (the upper half of the view)
    assert abs(float(mj[:200].mean()) - float(kin[:200].mean())) < 12


def test_the_robot_is_not_in_its_own_view_and_the_light_breathes():
    config, world, physics, _ = _world(
        start=Pose(0.0, 0.0, 0.0), light={"flicker_low": 0.45, "flicker_period_s": 2.0}
    )
    renderer = MujocoRenderer(physics, world.camera)
    at_start = renderer.ideal(world.pose)
    physics.place(Pose(0.3, -0.6, 0.0))  # the body elsewhere: the wall looks the same
    away = renderer.ideal(Pose(0.0, 0.0, 0.0))
    assert np.abs(at_start[:200] - away[:200]).mean() < 1.0
    physics.advance(1.0)  # half a breath: the main light at 45 %
    dim = renderer.ideal(Pose(0.0, 0.0, 0.0))
    ambient, main = config.world.light.ambient, config.world.light.intensity * math.sqrt(0.5)
    expected = (ambient + 0.45 * main) / (ambient + main)
    assert float(dim[:200].mean() / away[:200].mean()) == pytest.approx(expected, rel=0.08)
    assert breathing(0.0, 0.45, 2.0) == 1.0 and breathing(1.0, 0.45, 2.0) == pytest.approx(0.45)
    assert occluder_offset(3.0, 0.4, 12.0) == pytest.approx(0.4)


def test_the_occluder_slides_across_the_wall():
    _, world, physics, _ = _world(start=Pose(0.0, 0.0, 0.0), clutter={"occluder": True})
    renderer = MujocoRenderer(physics, world.camera)
    _, bare, bare_physics, _ = _world(start=Pose(0.0, 0.0, 0.0))
    wall = MujocoRenderer(bare_physics, bare.camera).ideal(bare.pose)
    first = renderer.ideal(world.pose)
    physics.advance(3.0)  # a quarter sweep: the panel 0.42 m to the right, out of view
    later = renderer.ideal(world.pose)
    centre = (slice(60, 220), slice(300, 340))
    assert np.abs(first - wall)[centre].mean() > 30  # the panel before the wall's centre
    assert np.abs(later - wall)[centre].mean() < 3  # gone: the wall as it is
