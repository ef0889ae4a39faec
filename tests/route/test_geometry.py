"""Route geometry against closed forms: poses between frames, a plane from a motion and a pose
from a plane (walls, the floor, any plane), image overlap, projection on a path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.core.errors import GeometryError
from hbvs.core.geometry import Pose, euclidean_homography, homography_from_pose, rotation
from hbvs.route.geometry import (
    check_plane,
    compose,
    euclidean,
    heading_of,
    image_overlap,
    path_lengths,
    plane_from_motion,
    plane_seen_from,
    point_at,
    pose_from_homography,
    project_on_path,
    relative_pose,
)

K = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])
PLANES = {
    "front wall 0.8 m": (np.array([0.0, 0.0, 1.0]), 0.8),
    "wall turned 30 deg": (np.array([math.sin(0.5), 0.0, math.cos(0.5)]), 1.1),
    "floor 0.4 m below": (np.array([0.0, 1.0, 0.0]), 0.4),
    "any plane": (np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8]), 0.7),
}
POSES = [Pose(0.1, -0.2, 0.3), Pose(-0.05, 0.12, -0.4), Pose(0.0, 0.05, 0.0)]


def test_relative_pose_and_compose_are_inverse_and_match_the_world_to_camera_map():
    a, b = Pose(0.3, -0.2, 0.7), Pose(-0.1, 0.4, -1.2)
    rel = relative_pose(a, b)
    back = compose(a, rel)
    assert back == pytest.approx(b)
    # the point b in a's camera axes: R(phi_a) (p_b - p_a), conventions page
    expected = rotation(a.phi) @ np.array([b.x - a.x, 0.0, b.z - a.z])
    assert (rel.x, rel.z) == pytest.approx((expected[0], expected[2]))
    assert rel.phi == pytest.approx(-1.9)


@pytest.mark.parametrize("name", PLANES)
@pytest.mark.parametrize("pose", POSES)
def test_the_pose_from_a_homography_and_the_plane_is_exact(name, pose):
    n, d = PLANES[name]
    M = euclidean_homography(homography_from_pose(pose, K, d, n), K)
    assert pose_from_homography(M, n / d) == pytest.approx(pose, abs=1e-9)


@pytest.mark.parametrize("name", PLANES)
def test_the_plane_from_a_known_motion_is_exact(name):
    n, d = PLANES[name]
    pose = POSES[0]
    M = euclidean_homography(homography_from_pose(pose, K, d, n), K)
    assert plane_from_motion(M, pose) == pytest.approx(n / d, abs=1e-9)


def test_a_turn_on_the_spot_gives_no_plane_and_a_wrong_plane_gives_a_wrong_pose():
    n, d = PLANES["front wall 0.8 m"]
    M = euclidean_homography(homography_from_pose(Pose(0.0, 0.0, 0.3), K, d, n), K)
    with pytest.raises(GeometryError, match="1 cm apart"):
        plane_from_motion(M, Pose(0.0, 0.0, 0.3))
    pose = POSES[1]
    M = euclidean_homography(homography_from_pose(pose, K, d, n), K)
    floor = PLANES["floor 0.4 m below"]
    wrong = pose_from_homography(M, floor[0] / floor[1])
    assert math.hypot(wrong.x - pose.x, wrong.z - pose.z) > 0.05


def test_a_plane_seen_from_another_camera_is_that_camera_s_plane():
    n, d = PLANES["wall turned 30 deg"]
    a, b = Pose(0.0, 0.0, 0.0), Pose(0.1, 0.2, 0.25)
    m_b = plane_seen_from(n / d, relative_pose(a, b))
    # the pose of a third camera, seen from b, through b's plane
    c = Pose(0.05, 0.3, 0.4)
    rel_bc = relative_pose(b, c)
    M = euclidean_homography(homography_from_pose(c, K, d, n), K)  # from a to c
    M_a_to_b = euclidean_homography(homography_from_pose(b, K, d, n), K)
    M_b_to_c = M @ np.linalg.inv(M_a_to_b)
    M_b_to_c /= M_b_to_c[1, 1]
    assert pose_from_homography(M_b_to_c, m_b) == pytest.approx(rel_bc, abs=1e-9)


def test_check_plane_refuses_what_is_no_plane():
    for bad in ([0.0, 0.0, 0.0], [math.nan, 0, 1], [0, 0, 1e4]):
        with pytest.raises(GeometryError):
            check_plane(np.array(bad, float))
    with pytest.raises(GeometryError, match="three"):
        check_plane(np.array([1.0, 2.0]))


def test_euclidean_of_a_centred_homography_is_k_inverse_h_k():
    pose, (n, d) = POSES[0], PLANES["front wall 0.8 m"]
    H = homography_from_pose(pose, K, d, n)
    T = np.array([[1, 0, -320.0], [0, 1, -240.0], [0, 0, 1]])
    centred = T @ H @ np.linalg.inv(T)
    centred /= centred[1, 1]
    assert euclidean(centred, 500.0, 500.0) == pytest.approx(euclidean_homography(H, K))


def test_image_overlap_of_identity_shift_and_zoom():
    assert image_overlap(np.eye(3), 640, 480) == pytest.approx(1.0)
    shift = np.array([[1.0, 0, 160], [0, 1, 0], [0, 0, 1]])
    assert image_overlap(shift, 640, 480) == pytest.approx(0.75)
    zoom_out = np.array([[0.5, 0, 160], [0, 0.5, 120], [0, 0, 1]])  # the key is a quarter
    assert image_overlap(zoom_out, 640, 480) == pytest.approx(0.25)
    mirror = np.array([[-1.0, 0, 640], [0, 1, 0], [0, 0, 1]])
    assert image_overlap(mirror, 640, 480) == 0.0
    behind = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, -1]])
    assert image_overlap(behind, 640, 480) == 0.0


def test_projection_on_a_path_gives_place_side_and_never_jumps_to_a_crossing():
    # a straight path north, then back south 0.1 m to the right (a hairpin)
    xz = np.array([[0.0, 0.0], [0.0, 1.0], [0.1, 1.0], [0.1, 0.0]])
    s = path_lengths(xz)
    assert s[-1] == pytest.approx(2.1)
    along, side, seg = project_on_path(xz, s, (-0.02, 0.5), 0.0, 1.0)
    assert (along, side, seg) == pytest.approx((0.5, 0.02, 0))  # 2 cm to the left (-x)
    along, side, _ = project_on_path(xz, s, (0.03, 0.5), 0.0, 1.0)
    assert side == pytest.approx(-0.03)  # right of the way north
    # near the return leg, but the window keeps the place on the first leg
    along, _, seg = project_on_path(xz, s, (0.08, 0.5), 0.3, 0.8)
    assert seg == 0 and along == pytest.approx(0.5)
    along, side, seg = project_on_path(xz, s, (0.08, 0.5), 1.2, 2.1)
    assert seg == 2 and along == pytest.approx(1.6) and side == pytest.approx(-0.02)
    assert point_at(xz, s, 1.05) == pytest.approx([0.05, 1.0])
    assert point_at(xz, s, 9.0) == pytest.approx([0.1, 0.0])


def test_heading_of_a_direction_follows_the_motion_model():
    # xdot = -sin(phi) v, zdot = cos(phi) v
    for phi in (0.0, 0.7, -2.0, 3.0):
        assert heading_of(np.array([-math.sin(phi), math.cos(phi)])) == pytest.approx(phi)
