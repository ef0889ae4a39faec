"""Teaching: when a key is due, the planes a key keeps, and a taught drive against exact
homographies (the planes come out as the scene's, the keys where the rule puts them)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.config.route import KeyRule
from hbvs.control.base import Command, Status
from hbvs.core.camera import Camera
from hbvs.core.geometry import Pose, homography_from_pose, normalise_homography, rotation
from hbvs.core.measurement import Measurement
from hbvs.route.folder import Key, read_route
from hbvs.route.geometry import plane_seen_from, relative_pose
from hbvs.route.teach import Teacher, cluster_planes, key_reason, settle_planes
from hbvs.runtime.step import Step

CAMERA = Camera.from_fov(640, 480, 60.0)
WALL_N, WALL_D = np.array([0.0, 0.0, 1.0]), 1.0  # the world's wall: z = 1 m


def plane_in(key: Pose) -> np.ndarray:
    """The wall as a key at ``key`` sees it: m = R n / (d - n . p)."""
    p = np.array([key.x, 0.0, key.z])
    return rotation(key.phi) @ WALL_N / (WALL_D - WALL_N @ p)


class ExactRegistrar:
    """Registration by the closed form: the wall's homography from the key to the frame."""

    def __init__(self, fail_at=()):
        self.fail_at = set(fail_at)

    def view(self, frame):
        return frame.truth

    def register(self, view, frame):
        if frame.t in self.fail_at:
            return Measurement.invalid(frame.t, "too few matches")
        rel = relative_pose(view, frame.truth)
        m = plane_in(view)
        d = 1.0 / np.linalg.norm(m)
        H = homography_from_pose(rel, CAMERA.K, d, m * d)
        return Measurement(
            t=frame.t,
            valid=True,
            H=normalise_homography(H, CAMERA.principal_point),
            matches=100,
            inliers=90,
        )


def _steps(n, v=0.05, w=0.0, dt=0.1, start=None):
    from hbvs.core.unicycle import integrate_unicycle

    pose = Pose(0.0, -0.5, 0.0) if start is None else start
    for k in range(n):
        command = Command(v, w, Status.RUNNING)
        yield Step(
            k,
            k * dt,
            Measurement.invalid(k * dt, "teaching"),
            command,
            (v, w),
            (v, w),
            None,
            None,
            pose,
        )
        pose = integrate_unicycle(pose, v, w, dt)


def test_the_key_rule_in_its_order():
    rule = KeyRule()
    assert key_reason(rule, False, 1.0, 1.0, 0.0, 0.0) == "lost"
    assert key_reason(rule, True, 0.5, 1.0, 0.0, 0.0) == "overlap"
    assert key_reason(rule, True, 0.9, 0.3, 0.0, 0.0) == "inliers"
    assert key_reason(rule, True, 0.9, 0.9, 0.15, 0.0) == "distance"
    assert key_reason(rule, True, 0.9, 0.9, 0.1, math.radians(-25)) == "turn"
    assert key_reason(rule, True, 0.9, 0.9, 0.1, math.radians(20)) == ""


def test_clusters_keep_each_surface_seen_enough_the_most_seen_first():
    rng = np.random.default_rng(3)
    wall, floor = np.array([0.0, 0.0, 1.2]), np.array([0.0, 2.5, 0.0])
    walls = [(wall + rng.normal(0, 0.02, 3), 0.05) for _ in range(12)]
    floors = [(floor + rng.normal(0, 0.05, 3), 0.06) for _ in range(6)]
    stray = [(np.array([3.0, 0.0, -1.0]), 0.05)]
    short = [(np.array([9.0, 9.0, 9.0]), 0.01)] * 20  # short baselines: ignored beside these
    planes = cluster_planes(walls + floors + stray + short)
    assert len(planes) == 2
    assert planes[0] == pytest.approx(wall, abs=0.03) and planes[1] == pytest.approx(
        floor, abs=0.08
    )
    assert cluster_planes([]) == ()
    only_short = cluster_planes([(wall, 0.01)] * 3)
    assert only_short[0] == pytest.approx(wall)


def test_a_key_without_planes_takes_its_neighbours_seen_from_its_pose():
    keys = [
        Key(0, Pose(0, 0, 0), 0.0),
        Key(1, Pose(0.1, 0.2, 0.3), 0.2),
        Key(2, Pose(0, 0.3, 0), 0.3),
    ]
    m0 = np.array([0.0, 0.0, 1.0])
    settled = settle_planes(keys, [(m0,), (), ()])
    expected = plane_seen_from(m0, relative_pose(keys[0].pose, keys[1].pose))
    assert settled[1].plane == pytest.approx(expected)
    assert settled[2].plane is not None
    back = settle_planes(keys, [(), (), (m0,)])
    assert back[0].plane == pytest.approx(
        plane_seen_from(m0, relative_pose(keys[2].pose, keys[0].pose))
    )


def test_a_straight_drive_gives_keys_every_15_cm_with_the_wall_s_planes(tmp_path):
    teacher = Teacher(tmp_path, CAMERA, KeyRule(), ExactRegistrar(), 0.1, {"kind": "test"})
    teacher.start(None)
    for step in _steps(100):  # 0.05 m/s for 10 s: 0.5 m
        teacher.step(step)
    teacher.close()
    keys = teacher.route.keys
    assert [k.reason for k in keys] == ["start", "distance", "distance", "distance", "end"]
    assert [round(k.s_m, 3) for k in keys[:4]] == [0.0, 0.15, 0.3, 0.45]
    for key in keys:
        assert key.plane == pytest.approx(plane_in(key.truth), rel=1e-6)
    route = read_route(tmp_path, images=False)
    assert len(route.keys) == 5 and route.source == {"kind": "test"}
    # odometry starts at the origin; the truth where the drive started
    assert route.path[0] == pytest.approx([0, 0, 0]) and route.path_truth[0] == pytest.approx(
        [0, -0.5, 0]
    )


def test_a_frame_that_cannot_register_makes_the_last_one_that_could_the_key(tmp_path):
    teacher = Teacher(tmp_path, CAMERA, KeyRule(), ExactRegistrar(fail_at={0.5}), 0.1, {})
    teacher.start(None)
    for step in _steps(8):
        teacher.step(step)
    teacher.close()
    keys = teacher.route.keys
    assert keys[1].reason == "lost" and keys[1].s_m == pytest.approx(0.02)  # the frame at 0.4 s
    assert keys[1].H_from_previous is not None


def test_a_turn_on_the_spot_takes_keys_by_turn_and_their_planes_from_neighbours(tmp_path):
    rule = KeyRule(min_overlap=0.2)  # the turn's limit comes first
    teacher = Teacher(tmp_path, CAMERA, rule, ExactRegistrar(), 0.1, {})
    teacher.start(None)
    steps = list(_steps(20, v=0.05)) + [
        Step(
            20 + k,
            2.0 + 0.1 * k,
            Measurement.invalid(0, ""),
            Command(0, 0.5, Status.RUNNING),
            (0, 0.5),
            (0, 0.5),
            None,
            None,
            s.truth,
        )
        for k, s in enumerate(_steps(14, v=0.0, w=0.5, start=Pose(0.0, -0.4, 0.0)))
    ]
    for step in steps:
        teacher.step(step)
    teacher.close()
    keys = teacher.route.keys
    assert [k.reason for k in keys] == ["start", "turn", "end"]
    assert keys[1].pose.phi == pytest.approx(math.radians(25), abs=0.05)
    # the frames after the turn's key did not move: its plane is its neighbour's, carried
    assert keys[1].plane == pytest.approx(plane_in(keys[1].truth), rel=1e-6)
