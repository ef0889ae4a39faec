"""Dead-time compensation: the pose carried over the commands still in flight."""

import math

import pytest

from hbvs.control.predict import CommandHistory, predict
from hbvs.core.geometry import Pose


def test_a_straight_command_carries_the_pose_along_the_heading():
    # 0.1 m/s for the 0.2 s between the image and the new command, heading 90 deg left: -x
    p = predict(Pose(0.0, -0.4, math.pi / 2), 1.0, 1.2, [(0.9, 0.1, 0.0)])
    assert (p.x, p.z, p.phi) == pytest.approx((-0.02, -0.4, math.pi / 2), abs=1e-12)


def test_only_the_part_of_each_command_after_the_image_counts():
    # a turn at 1 rad/s from 0.5 s, then a stop from 1.1 s: of [1.0, 1.3] only 0.1 s turns
    sent = [(0.5, 0.0, 1.0), (1.1, 0.0, 0.0)]
    p = predict(Pose(0.0, 0.0, 0.0), 1.0, 1.3, sent)
    assert p.phi == pytest.approx(0.1) and (p.x, p.z) == pytest.approx((0.0, 0.0))


def test_the_history_drops_commands_that_never_took_effect_and_predicts_nothing_empty():
    h = CommandHistory()
    pose = Pose(0.1, -0.2, 0.3)
    assert h.predict(pose, 0.0, 0.1) == pose
    h.record(1.0, 0.1, 0.0)
    h.record(1.0, 0.0, 0.0)  # the same start: the first never acted
    p = h.predict(pose, 1.0, 0.5)
    assert (p.x, p.z, p.phi) == pytest.approx((pose.x, pose.z, pose.phi))
    h.clear()
    h.record(0.9, 0.05, 0.0)
    moved = h.predict(Pose(0.0, 0.0, 0.0), 1.0, 0.2)
    assert moved.z == pytest.approx(0.01)
