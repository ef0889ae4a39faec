"""The motion of a robot someone else drives, as hbvs hears it: commands integrated as a
unicycle, odometry poses in ROS's axes turned into the route's frame."""

from __future__ import annotations

import math

import pytest

from hbvs.core.geometry import Pose
from hbvs.core.unicycle import integrate_unicycle
from hbvs.route.heard import HeardMotion


def test_commands_are_held_until_the_next_and_at_most_hold_s():
    heard = HeardMotion("commands", hold_s=1.0)
    assert heard.pose(0.0) is None  # nothing heard: where the robot is is not known
    heard.command(1.0, 0.1, 0.0)
    assert heard.pose(1.0) == Pose(0.0, 0.0, 0.0)  # the first pose asked for is the origin
    assert heard.pose(3.0).z == pytest.approx(0.1)  # held 1 s, then the driver stops
    heard.command(3.5, 0.0, 0.5)  # a left turn on the spot, 1 s
    heard.command(4.5, 0.1, 0.0)  # then forward, 1 s: to the left of the route's start
    pose = heard.pose(5.5)
    assert pose.phi == pytest.approx(0.5)
    expected = integrate_unicycle(Pose(0.0, 0.1, 0.5), 0.1, 0.0, 1.0)
    assert (pose.x, pose.z) == pytest.approx((expected.x, expected.z))
    assert pose.x < 0  # x is to the right: a left turn then forward goes to negative x


def test_heading_is_unwrapped_along_the_commands():
    heard = HeardMotion("commands", hold_s=10.0)
    heard.command(0.0, 0.0, 1.0)
    heard.pose(0.0)
    assert heard.pose(8.0).phi == pytest.approx(8.0)  # more than a turn: not wrapped


def test_odometry_in_ros_axes_is_placed_in_the_route_frame_of_the_first_pose():
    heard = HeardMotion("odometry")
    heard.odometry(0.0, 2.0, 1.0, math.pi / 2, 0.0, 0.0)  # facing ROS +y (left)
    assert heard.pose(0.0) == Pose(0.0, 0.0, 0.0)
    heard.odometry(1.0, 2.0, 1.3, math.pi / 2, 0.3, 0.0)  # 0.3 m ahead of where it started
    pose = heard.pose(1.0)
    assert (pose.x, pose.z, pose.phi) == pytest.approx((0.0, 0.3, 0.0))
    heard.odometry(2.0, 2.1, 1.3, math.pi / 2, 0.0, 0.0)  # ROS +x is now to its right
    assert heard.pose(2.0).x == pytest.approx(0.1)


def test_odometry_heading_is_unwrapped_across_pi():
    heard = HeardMotion("odometry")
    heard.odometry(0.0, 0.0, 0.0, 3.1, 0.0, 1.0)
    heard.pose(0.0)
    heard.odometry(0.1, 0.0, 0.0, -3.1, 0.0, 1.0)  # 0.083 rad further left, not 6.2 back
    assert heard.pose(0.1).phi == pytest.approx(2 * math.pi - 6.2)


def test_standing_still_is_counted_from_the_last_motion_and_nonsense_is_not_heard():
    heard = HeardMotion("commands", hold_s=1.0)
    heard.command(0.0, 0.0, 0.0)
    assert heard.still_for(5.0) is None  # it never moved
    heard.command(1.0, 0.05, 0.0)
    assert heard.moving(1.5) == (0.05, 0.0) and heard.still_for(1.5) == 0.0
    assert heard.moving(2.5) == (0.0, 0.0)  # no command for longer than hold_s
    assert heard.still_for(2.5) == pytest.approx(0.5)  # the driver stopped it at 2.0
    heard.command(3.0, 0.05, 0.0)
    heard.command(3.2, 0.0, 0.0)  # told to stop
    assert heard.still_for(6.0) == pytest.approx(2.8)
    heard.command(6.5, math.nan, 0.0)
    heard.odometry(6.5, math.inf, 0.0, 0.0, 0.0, 0.0)
    assert heard.heard == 4 and heard.moving(6.6) == (0.0, 0.0)


def test_only_commands_or_odometry_are_heard():
    with pytest.raises(ValueError, match="kind"):
        HeardMotion("joystick")
