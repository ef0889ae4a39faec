"""The simulator's drive: exact unicycle, and stepper wheels that move in whole steps."""

from __future__ import annotations

import math

import pytest

from hbvs.core.camera import Camera
from hbvs.core.geometry import Pose
from hbvs.robot.diffdrive import DiffDrive
from hbvs.sim.world import SimDrive, Wall, World

CAMERA = Camera.from_fov(640, 480, 60.0)


def _drive(whole_steps):
    world = World(CAMERA, Wall(0.5), Pose(0.0, -0.3, 0.0))
    return world, SimDrive(world, DiffDrive(), whole_steps)


def test_continuous_wheels_move_exactly_as_commanded():
    world, drive = _drive(False)
    drive.apply(0.001, 0.0, 0.1)
    assert world.pose.z == pytest.approx(-0.3 + 1e-4, abs=1e-15)


def test_stepper_wheels_round_the_rate_and_move_whole_steps():
    world, drive = _drive(True)
    step = DiffDrive().metres_per_step
    # 0.3 steps/s rounds to 0: nothing moves, however long, and the drive says so
    for _ in range(50):
        assert drive.apply(0.3 * step, 0.0, 0.1) == (0.0, 0.0)
    assert world.pose.z == -0.3
    # 1 step/s for 0.1 s periods: one whole step every tenth period
    z, reported = [], []
    for _ in range(30):
        reported.append(drive.apply(1.0 * step, 0.0, 0.1))
        z.append(world.pose.z)
    moved = [round((b - a) / step) for a, b in zip([-0.3, *z[:-1]], z, strict=True)]
    assert moved.count(1) == 3 and set(moved) == {0, 1}
    assert [v * 0.1 / step for v, _ in reported] == pytest.approx(moved)  # what it moved
    assert world.pose.z == pytest.approx(-0.3 + 3 * step)


def test_a_turn_in_whole_steps_turns_by_whole_steps_over_the_axle():
    world, drive = _drive(True)
    robot = DiffDrive()
    w = 2 * 3 * robot.metres_per_step / robot.axle_m  # 3 steps/s on each wheel, opposite
    drive.apply(0.0, w, 1.0)
    assert world.pose.phi == pytest.approx(6 * robot.metres_per_step / robot.axle_m)
    assert math.degrees(robot.metres_per_step / robot.axle_m) == pytest.approx(0.139, abs=1e-3)


def test_stop_drops_the_fraction_of_a_step():
    world, drive = _drive(True)
    step = DiffDrive().metres_per_step
    for _ in range(9):
        drive.apply(step, 0.0, 0.1)  # 0.9 of a step owed
    drive.stop()
    drive.apply(step, 0.0, 0.1)
    assert world.pose.z == -0.3


def test_slip_moves_the_robot_unlike_its_odometry_which_does_not_know():
    world = World(CAMERA, Wall(0.5), Pose(0.0, -0.3, 0.0))
    drive = SimDrive(world, DiffDrive(), False, (), (0.1, math.radians(20.0)))  # 20 deg/m
    carried = drive.apply(0.05, 0.0, 1.0)
    assert carried == (0.05, 0.0)  # the odometry's
    assert world.pose.phi == pytest.approx(math.radians(1.0))  # 5 cm rolled: 1 degree
    assert math.hypot(world.pose.x, world.pose.z + 0.3) == pytest.approx(0.055, rel=1e-3)
    before = world.pose
    drive.apply(0.0, 0.0, 1.0)  # standing still, nothing drifts
    assert world.pose == before
    b = DiffDrive().axle_m
    drive.apply(0.0, 0.2, 1.0)  # on the spot: each wheel rolls 0.1 b m, and drifts with it
    turned = world.pose.phi - before.phi
    assert turned == pytest.approx(0.2 * 1.1 + math.radians(20.0) * 0.1 * b)
