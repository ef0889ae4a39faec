"""The polar law of Aicardi et al. (1995): its state, its equations and its Lyapunov function."""

import math

import numpy as np
import pytest

from hbvs.control.base import Status
from hbvs.control.polar import (
    PolarController,
    PolarParams,
    lyapunov_rate,
    polar_law,
    polar_state,
)
from hbvs.core.geometry import Pose, ScaledPose
from hbvs.core.measurement import Measurement
from hbvs.core.unicycle import integrate_unicycle
from hbvs.robot.diffdrive import DiffDrive


def _m(x, z, phi, t=0.0, d=0.5):
    pose = ScaledPose(x / d, z / d, phi)
    return Measurement(t=t, valid=True, H=np.eye(3), pose_scaled=pose, latency_s=0.0)


def test_the_polar_state_of_known_poses():
    # straight behind the goal, facing it: the goal dead ahead
    assert polar_state(0.0, -0.4, 0.0) == pytest.approx((0.4, 0.0, 0.0))
    # 0.1 m to the right of the axis 0.1 m behind: the goal 45 deg to the left, in both frames
    e, alpha, theta = polar_state(0.1, -0.1, 0.0)
    assert e == pytest.approx(math.sqrt(0.02))
    assert theta == pytest.approx(math.pi / 4) and alpha == pytest.approx(math.pi / 4)
    # already turned 45 deg left toward it: alpha 0, theta still 45 deg
    e, alpha, theta = polar_state(0.1, -0.1, math.pi / 4)
    assert alpha == pytest.approx(0.0, abs=1e-12) and theta == pytest.approx(math.pi / 4)


def test_the_law_is_its_equations():
    e, alpha, theta, gamma, k, h = 0.3, 0.4, -0.2, 2.0, 4.0, 1.5
    u, w = polar_law(e, alpha, theta, gamma, k, h)
    assert u == pytest.approx(gamma * math.cos(alpha) * e)
    expected = k * alpha + gamma * math.cos(alpha) * math.sin(alpha) / alpha * (alpha + h * theta)
    assert w == pytest.approx(expected)
    # at alpha = 0 the sin(alpha) / alpha factor is 1, not a division by zero
    assert polar_law(0.3, 0.0, 0.1, gamma, k, h)[1] == pytest.approx(gamma * h * 0.1)


def test_the_lyapunov_function_falls_as_derived_at_random_states():
    rng = np.random.default_rng(3)
    lam, gamma, k, h = 1.0, 2.0, 4.0, 1.0
    for _ in range(200):
        e = rng.uniform(0.01, 1.0)
        alpha, theta = rng.uniform(-3.0, 3.0, 2)
        u, w = polar_law(e, alpha, theta, gamma, k, h)
        rate = lyapunov_rate(e, alpha, theta, u, w, lam, h)
        derived = -lam * gamma * math.cos(alpha) ** 2 * e * e - k * alpha * alpha
        assert rate == pytest.approx(derived, abs=1e-12)
        assert rate <= 1e-15
        # the same under one common scale of (u, w): the saturation keeps the sign
        assert lyapunov_rate(e, alpha, theta, 0.3 * u, 0.3 * w, lam, h) <= 1e-15


def test_on_exact_poses_it_homes_within_the_wheel_limit():
    drive = DiffDrive()
    c = PolarController(PolarParams(predict=False), drive.limit)
    pose, dt = Pose(0.12, -0.40, math.radians(20.0)), 0.1
    for k in range(400):
        cmd = c.update(_m(pose.x, pose.z, pose.phi, k * dt))
        if cmd.status is Status.CONVERGED:
            break
        left, right = drive.wheel_speeds(cmd.v, cmd.w)
        assert max(abs(left), abs(right)) <= drive.max_wheel_speed + 1e-12
        pose = integrate_unicycle(pose, cmd.v, cmd.w, dt)
    assert cmd.status is Status.CONVERGED
    assert math.hypot(pose.x, pose.z) <= 0.001 and abs(math.degrees(pose.phi)) <= 0.1


def test_an_invalid_frame_holds_still():
    c = PolarController(PolarParams())
    cmd = c.update(Measurement.invalid(0.0, "frame dropped"))
    assert cmd.status is Status.HOLD and (cmd.v, cmd.w) == (0.0, 0.0)
