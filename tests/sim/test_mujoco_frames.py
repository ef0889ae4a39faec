"""The MuJoCo world's frames and wheels: check values, no MuJoCo needed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.core.errors import ConfigError
from hbvs.core.geometry import rotation
from hbvs.robot.diffdrive import DiffDrive
from hbvs.sim.mujoco_frames import Wheels, camera_quat, to_mujoco, yaw_quat


def _quat_matrix(q):
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_target_frame_maps_to_mujoco_ahead_left_up():
    h = 0.03
    # the wall centre 0.5 m ahead at the camera's height; a point right of it; one below it
    got = to_mujoco(np.array([[0.0, 0.0, 0.5], [0.1, 0.0, 0.5], [0.0, 0.03, 0.5]]), h)
    assert got == pytest.approx(np.array([[0.5, 0.0, 0.03], [0.5, -0.1, 0.03], [0.5, 0.0, 0.0]]))
    # a rotation: handedness kept (x right, y down, z ahead is right-handed; so is X, Y, Z)
    M = np.array([to_mujoco(e, 0.0) for e in np.eye(3)]).T
    assert np.linalg.det(M) == pytest.approx(1.0)


@pytest.mark.parametrize("phi", [0.0, 0.3, -1.2, math.pi / 2, 3.0])
def test_camera_quat_looks_along_the_heading_as_the_target_frame_says(phi):
    R = _quat_matrix(camera_quat(phi))  # columns: the camera's x (right), y (up), z (back)
    # in the target frame a camera at heading phi looks along R(phi)^T e_z and its x is
    # R(phi)^T e_x (conventions, report (3.2)); mapped to MuJoCo
    ahead_t = rotation(phi).T @ np.array([0.0, 0.0, 1.0])
    right_t = rotation(phi).T @ np.array([1.0, 0.0, 0.0])
    assert -R[:, 2] == pytest.approx(to_mujoco(ahead_t, 0.0), abs=1e-12)
    assert R[:, 0] == pytest.approx(to_mujoco(right_t, 0.0), abs=1e-12)
    assert R[:, 1] == pytest.approx([0.0, 0.0, 1.0], abs=1e-12)
    assert np.linalg.norm(camera_quat(phi)) == pytest.approx(1.0)
    # the body's yaw quaternion turns +X (ahead) to the same heading
    assert _quat_matrix(yaw_quat(phi))[:, 0] == pytest.approx(-R[:, 2], abs=1e-12)


def test_wheels_carry_the_slip_faults_physically():
    robot = DiffDrive()
    same = Wheels.of(robot)
    assert same.left_m == same.right_m == robot.wheel_radius_m
    # 2 % long wheels, and 0.1 rad more turn a metre rolled
    w = Wheels.of(robot, 0.02, 0.1)
    mean = 0.5 * (w.left_m + w.right_m)
    assert mean == pytest.approx(1.02 * robot.wheel_radius_m)
    # both wheels at the same rate: turn per metre = 2 (r_r - r_l) / (axle (r_r + r_l))
    drift = 2 * (w.right_m - w.left_m) / (robot.axle_m * (w.right_m + w.left_m))
    assert drift == pytest.approx(0.1)
    with pytest.raises(ConfigError, match="drift is too large"):
        Wheels.of(robot, 0.0, 100.0)
