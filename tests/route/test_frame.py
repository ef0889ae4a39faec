"""The route's frame for recordings: the follower's pose from its telemetry, the truth moved
into the taught start's frame."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.control.base import Command, Status
from hbvs.core.geometry import Pose
from hbvs.core.measurement import Measurement
from hbvs.route.frame import ROUTE_FRAME, pose_from_telemetry, repeat_frame, teach_frame
from hbvs.runtime.step import Step


def _step(telemetry):
    command = Command(0.0, 0.0, Status.RUNNING, "", telemetry)
    return Step(0, 0.0, Measurement.invalid(0.0, "-"), command, (0.0, 0.0), (0.0, 0.0))


def test_the_pose_is_read_from_the_telemetry_in_degrees():
    pose = pose_from_telemetry({"x_route_m": 0.1, "z_route_m": 0.5, "phi_route_deg": 90.0})
    assert (pose.x, pose.z, pose.phi) == pytest.approx((0.1, 0.5, math.pi / 2))
    assert pose_from_telemetry({"x_route_m": 0.1, "z_route_m": 0.5}) is None
    assert pose_from_telemetry({"x_route_m": 0.1, "z_route_m": np.nan, "phi_route_deg": 0}) is None


def test_the_truth_is_moved_into_the_taught_start_frame():
    """The taught start at (1, 2) facing left (90 deg): a point 0.3 m further left in the arena
    is 0.3 m straight ahead of it, and the heading is counted from the start's."""
    path = np.array([[0.0, 0.0, 0.0], [0.0, 0.3, 0.0]])
    frame = repeat_frame(path, Pose(1.0, 2.0, math.pi / 2))
    # the camera's forward (z) at phi = 90 deg points to -x of the arena (counter-clockwise)
    moved = frame.truth(Pose(0.7, 2.0, math.pi / 2 + 0.1))
    assert (moved.x, moved.z, moved.phi) == pytest.approx((0.0, 0.3, 0.1), abs=1e-12)
    assert frame.name == ROUTE_FRAME
    assert [line.tolist() for line in frame.lines] == [[[0.0, 0.0], [0.0, 0.3]]]
    tel = {"x_route_m": 0.0, "z_route_m": 0.3, "phi_route_deg": 0.0}
    assert frame.estimate(_step(tel)) == Pose(0.0, 0.3, 0.0)
    assert frame.estimate(_step({})) is None  # localising: no pose yet


def test_on_a_robot_the_truth_is_left_alone_and_teaching_estimates_by_odometry():
    odometry = [None]
    frame = teach_frame(lambda: odometry[0], None)
    assert frame.truth(Pose(1.0, 2.0, 0.3)) == Pose(1.0, 2.0, 0.3)
    assert frame.estimate(_step({})) is None
    odometry[0] = Pose(0.2, 0.4, 0.0)
    assert frame.estimate(_step({})) == Pose(0.2, 0.4, 0.0)
    assert frame.lines == ()
