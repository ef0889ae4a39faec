"""A bag's motion: its odometry topic, or its commands; which topic, when several could be."""

from __future__ import annotations

import math

import pytest

from hbvs.core.errors import InputError
from hbvs.sources import bag_msgs as msgs
from hbvs.sources.bag_motion import read_motion

from ..bags import odometry_msg, twist_stamped_msg, write_bag


def _twist(v, w):
    types = msgs.typestore().types
    vec = types["geometry_msgs/msg/Vector3"]
    return types[msgs.TWIST](linear=vec(x=v, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=w))


def test_odometry_is_preferred_and_read_in_time_order(tmp_path):
    odom = "nav_msgs/msg/Odometry"
    bag = write_bag(
        tmp_path / "b",
        [
            ("/odom", odom, 20, odometry_msg(2_000, 1.0, 2.0, 0.5)),
            ("/odom", odom, 10, odometry_msg(1_000, 0.0, 0.0, -0.25)),
            ("/cmd_vel", msgs.TWIST, 15, _twist(0.1, 0.2)),
        ],
    )
    m = read_motion(bag)
    assert (m.kind, m.topic, m.t_ns.tolist()) == ("odometry", "/odom", [1_000, 2_000])
    assert m.values.ravel().tolist() == pytest.approx([0.0, 0.0, -0.25, 1.0, 2.0, 0.5])
    c = read_motion(bag, cmd_topic="/cmd_vel")  # named: the commands, though odometry is there
    assert (c.kind, c.t_ns.tolist(), c.values.tolist()) == ("commands", [15], [[0.1, 0.2, 0.0]])


def test_stamped_commands_use_their_stamps_and_several_topics_must_be_named(tmp_path):
    bag = write_bag(
        tmp_path / "b",
        [
            ("/a/cmd_vel", "geometry_msgs/msg/TwistStamped", 99, twist_stamped_msg(7, 0.05, -1.0)),
            ("/b/cmd_vel", msgs.TWIST, 5, _twist(0.0, 0.0)),
        ],
    )
    with pytest.raises(InputError, match=r"2 command topics \(/a/cmd_vel, /b/cmd_vel\)"):
        read_motion(bag)
    m = read_motion(bag, cmd_topic="/a/cmd_vel")
    assert m.t_ns.tolist() == [7] and m.values[0].tolist() == [0.05, -1.0, 0.0]


def test_values_that_are_not_finite_are_refused(tmp_path):
    bag = write_bag(tmp_path / "b", [("/cmd_vel", msgs.TWIST, 5, _twist(math.nan, 0.0))])
    with pytest.raises(InputError, match="not finite"):
        read_motion(bag)
