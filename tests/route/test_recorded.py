"""A recorded drive's odometry at its frames' times: poses interpolated, commands integrated."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.core.errors import InputError
from hbvs.route.recorded import CommandTrack, PoseTrack, ros_to_route


def test_ros_axes_become_hbvs_axes():
    """ROS: x forward, y left. hbvs: x right, z forward; a left turn is positive in both."""
    p = ros_to_route(2.0, 0.5, 0.3)
    assert (p.x, p.z, p.phi) == (-0.5, 2.0, 0.3)


def test_poses_are_interpolated_relative_to_the_first_asked_and_unwrapped():
    """An odometry frame whose start faces +y (yaw 90 deg): driving 1 m along +y is 1 m
    forward; the yaw crosses +-180 deg without a jump."""
    t = np.array([0.0, 1.0, 2.0])
    values = np.array([[5.0, 0.0, math.pi / 2], [5.0, 1.0, math.pi / 2], [5.0, 1.0, -3.0]])
    track = PoseTrack(t, values)
    assert track.at(0.0) == (0.0, 0.0, 0.0)
    mid = track.at(0.5)
    assert (mid.x, mid.z, mid.phi) == pytest.approx((0.0, 0.5, 0.0), abs=1e-12)
    end = track.at(2.0)  # from 90 deg to -3 rad the short way: +1.71 rad more, not -4.57
    assert end.phi == pytest.approx(2 * math.pi - 3.0 - math.pi / 2)
    assert track.covers(1.5) and not track.covers(2.5) and not track.covers(-0.1)
    with pytest.raises(InputError):
        PoseTrack(np.array([0.0]), np.array([[0.0, 0.0, 0.0]]))


def test_commands_integrate_as_an_arc_and_stop_after_their_hold():
    """v = 0.1 m/s, w = 0.5 rad/s for 2 s: an arc of radius 0.2 m; then nothing came for
    longer than the hold, so the robot stood."""
    track = CommandTrack(np.array([1.0]), np.array([0.1]), np.array([0.5]), hold_s=2.0)
    assert not track.covers(0.5)
    assert track.at(1.0) == (0.0, 0.0, 0.0)
    r, a = 0.2, 1.0
    end = track.at(3.0)
    # a left arc: the centre is at x = -r (left); forward z
    assert (end.x, end.z, end.phi) == pytest.approx((-r * (1 - math.cos(a)), r * math.sin(a), a))
    assert track.at(10.0) == pytest.approx(end)  # held 2 s at most
    with pytest.raises(ValueError, match="forward in time"):
        track.at(2.0)


def test_each_command_holds_until_the_next():
    t = np.array([0.0, 1.0, 2.0])
    track = CommandTrack(t, np.array([0.1, 0.0, 0.2]), np.zeros(3))
    assert track.at(0.0).z == 0.0
    assert track.at(1.5).z == pytest.approx(0.1)  # 1 s at 0.1, then standing
    assert track.at(2.5).z == pytest.approx(0.2)  # and 0.5 s at 0.2
