"""Geometry: the conventions page's check values, closed forms against fitted homographies."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.core.errors import GeometryError
from hbvs.core.geometry import (
    Pose,
    centre_homography,
    decompose_planar,
    decoupling_inverse,
    decoupling_matrix,
    epipoles_from_pose,
    euclidean_homography,
    homography_from_pose,
    intrinsic_matrix,
    normalise_homography,
    outputs_from_pose,
    pixel_homography,
    plane_normal,
    psi_from_epipole,
    psi_from_pose,
    rotation,
    transfer_distance,
    transfer_points,
    uncentre_homography,
    wrap_angle,
)
from hbvs.core.unicycle import integrate_unicycle
from hbvs.vision.homography import fit_homography_dlt

from ..support import ALPHA, NZ_OVER_DPI, WALL_D

# (pose, h13, h33, e_cx, e_tx, psi_deg) from docs/conventions.md
CHECK = [
    (Pose.from_degrees(0.12, -0.40, 20), 195.0550, 1.773532, 28.8364, -150.0000, 16.6992),
    (Pose.from_degrees(0.05, -0.50, 5), 37.3460, 2.001105, -6.2014, -50.0000, 5.7106),
]


def test_rotation_matches_report_matrix():
    R = rotation(math.radians(30))
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    np.testing.assert_allclose(R, [[c, 0, s], [0, 1, 0], [-s, 0, c]])
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)


@pytest.mark.parametrize(("pose", "h13", "h33", "e_cx", "e_tx", "psi_deg"), CHECK)
def test_check_values(pose, h13, h33, e_cx, e_tx, psi_deg, K_check):
    got13, got33 = outputs_from_pose(pose, ALPHA, NZ_OVER_DPI)
    assert got13 == pytest.approx(h13, abs=5e-4)
    assert got33 == pytest.approx(h33, abs=5e-7)
    ecx, etx = epipoles_from_pose(pose, ALPHA)
    assert ecx == pytest.approx(e_cx, abs=5e-4)
    assert etx == pytest.approx(e_tx, abs=5e-4)
    assert math.degrees(psi_from_pose(pose)) == pytest.approx(psi_deg, abs=5e-5)
    assert math.degrees(psi_from_epipole(etx, ALPHA)) == pytest.approx(psi_deg, abs=5e-5)
    # the closed form of the whole matrix agrees with (4.4)
    H = normalise_homography(homography_from_pose(pose, K_check, WALL_D), (0.0, 0.0))
    assert H[0, 2] == pytest.approx(h13, abs=5e-4)
    assert H[2, 2] == pytest.approx(h33, abs=5e-7)


def test_full_normalised_matrix_at_report_start(K_check):
    H = homography_from_pose(CHECK[0][0], K_check, WALL_D)
    expected = [[0.939693, 0, 195.055014], [0, 1, 0], [-0.000684, 0, 1.773532]]
    np.testing.assert_allclose(normalise_homography(H, (0, 0)), expected, atol=5e-7)


def test_target_pose_gives_identity_and_undefined_epipoles(K_check):
    H = homography_from_pose(Pose(0, 0, 0), K_check, WALL_D)
    np.testing.assert_allclose(H, np.eye(3), atol=1e-15)
    assert outputs_from_pose(Pose(0, 0, 0), ALPHA, NZ_OVER_DPI) == (0.0, 1.0)
    assert all(math.isnan(e) for e in epipoles_from_pose(Pose(0, 0, 0), ALPHA))
    assert math.isnan(psi_from_pose(Pose(0, 0, 0)))


def test_homography_uses_outer_product_not_dot_product(K_check):
    # p n^T is a rank-one matrix; a dot product would add a scalar to the diagonal instead.
    pose = Pose(0.1, -0.3, 0.0)
    H = normalise_homography(homography_from_pose(pose, K_check, WALL_D), (0, 0))
    assert H[0, 0] == pytest.approx(1.0)  # x translation does not scale x on a frontal wall
    assert H[0, 2] == pytest.approx(ALPHA * -0.1 / WALL_D)


def _wall_points(rng, n=40, d=WALL_D, normal=None):
    normal = plane_normal(0.0) if normal is None else normal
    u = np.array([normal[2], 0.0, -normal[0]])
    centre = np.array([0.0, 0.0, d / normal[2]])
    a, b = rng.uniform(-0.3, 0.3, n), rng.uniform(-0.2, 0.2, n)
    return centre + np.outer(a, u) + np.outer(b, [0, 1, 0])


def _project(K, pose, X):
    Xc = (rotation(pose.phi) @ (X - np.array([pose.x, 0.0, pose.z])).T).T
    uv = (K @ Xc.T).T
    return uv[:, :2] / uv[:, 2:3]


@pytest.mark.parametrize("tilt_deg", [0.0, 15.0, -25.0])
def test_closed_form_equals_dlt_of_projected_points(rng, tilt_deg):
    K = intrinsic_matrix(554.3, 554.3, 319.5, 239.5)
    n = plane_normal(math.radians(tilt_deg))
    X = _wall_points(rng, normal=n)
    pose = Pose.from_degrees(0.12, -0.40, 20)
    target = _project(K, Pose(0, 0, 0), X)
    current = _project(K, pose, X)
    H_fit = fit_homography_dlt(target, current)
    H_closed = homography_from_pose(pose, K, WALL_D, n)
    np.testing.assert_allclose(transfer_points(H_closed, target), current, atol=1e-6)
    np.testing.assert_allclose(H_fit / H_fit[2, 2], H_closed / H_closed[2, 2], rtol=1e-6, atol=1e-9)


def test_centring_round_trip_and_pixel_scaling(K_check, rng):
    H = rng.normal(size=(3, 3)) + np.eye(3) * 3
    pp = (319.5, 239.5)
    np.testing.assert_allclose(uncentre_homography(centre_homography(H, pp), pp), H, atol=1e-9)
    Hn = normalise_homography(H, pp)
    assert Hn[1, 1] == pytest.approx(1.0)
    Hp = pixel_homography(Hn, pp)
    assert Hp[2, 2] == pytest.approx(1.0)
    np.testing.assert_allclose(Hp, H / H[2, 2], atol=1e-9)


def test_decoupling_matrix_against_finite_differences():
    pose = Pose.from_degrees(0.12, -0.40, 20)
    for v, w in [(0.02, 0.0), (0.0, 0.3), (-0.05, 0.2)]:
        h0 = np.array(outputs_from_pose(pose, ALPHA, NZ_OVER_DPI))
        L = decoupling_matrix(*h0, ALPHA, NZ_OVER_DPI)
        eps = 1e-6
        ahead = integrate_unicycle(pose, v, w, eps)
        behind = integrate_unicycle(pose, v, w, -eps)
        rate = (
            np.array(outputs_from_pose(ahead, ALPHA, NZ_OVER_DPI))
            - np.array(outputs_from_pose(behind, ALPHA, NZ_OVER_DPI))
        ) / (2 * eps)
        np.testing.assert_allclose(L @ [v, w], rate, rtol=1e-6, atol=1e-7)


def test_law_matrix_is_the_inverse_of_L():
    for h13, h33 in [(195.055, 1.7735), (-40.0, 0.8), (0.1, 1.0)]:
        L = decoupling_matrix(h13, h33, ALPHA, NZ_OVER_DPI)
        np.testing.assert_allclose(
            L @ decoupling_inverse(h13, h33, ALPHA, NZ_OVER_DPI), np.eye(2), atol=1e-12
        )
    with pytest.raises(GeometryError, match="singular"):
        decoupling_inverse(10.0, 0.0, ALPHA, NZ_OVER_DPI)


@pytest.mark.parametrize("tilt_deg", [0.0, 17.0])
@pytest.mark.parametrize("pose", [c[0] for c in CHECK] + [Pose.from_degrees(-0.2, -0.7, -25)])
def test_planar_decomposition_recovers_scaled_pose(pose, tilt_deg):
    K = intrinsic_matrix(554.3, 550.0, 319.5, 239.5)
    n = plane_normal(math.radians(tilt_deg))
    M = euclidean_homography(homography_from_pose(pose, K, WALL_D, n), K)
    sp = decompose_planar(M, n[0] / n[2])
    assert sp.phi == pytest.approx(pose.phi, abs=1e-12)
    assert sp.x_over_d == pytest.approx(pose.x / WALL_D, abs=1e-12)
    assert sp.z_over_d == pytest.approx(pose.z / WALL_D, abs=1e-12)
    # epipoles and psi from the homography alone equal the pose's
    np.testing.assert_allclose(sp.epipoles(554.3), epipoles_from_pose(pose, 554.3), rtol=1e-9)
    assert sp.psi == pytest.approx(psi_from_pose(pose), abs=1e-12)


def test_conventions_page_decomposition_formulas(K_check):
    pose = CHECK[0][0]
    M = euclidean_homography(homography_from_pose(pose, K_check, WALL_D), K_check)
    phi = math.atan2(-M[2, 0], M[0, 0])
    a = math.cos(phi) * (M[0, 2] - math.sin(phi)) - math.sin(phi) * (M[2, 2] - math.cos(phi))
    b = math.sin(phi) * (M[0, 2] - math.sin(phi)) + math.cos(phi) * (M[2, 2] - math.cos(phi))
    assert a == pytest.approx(pose.x * NZ_OVER_DPI)
    assert b == pytest.approx(pose.z * NZ_OVER_DPI)
    sp = decompose_planar(M)
    assert sp.x_over_d == pytest.approx(-a * 1.0)  # x/d = -x nZ/d_pi for a frontal wall
    assert sp.z_over_d == pytest.approx(-b * 1.0)


def test_wrap_angle():
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    np.testing.assert_allclose(wrap_angle(np.array([0.1, -7.0])), [0.1, -7.0 + 2 * math.pi])


def test_shapes_are_checked():
    with pytest.raises(GeometryError, match="3x3"):
        normalise_homography(np.eye(2), (0, 0))
    with pytest.raises(GeometryError, match="N x 2"):
        transfer_points(np.eye(3), np.zeros((3, 3)))
    with pytest.raises(GeometryError, match="positive"):
        homography_from_pose(Pose(0, 0, 0), np.eye(3), 0.0)


def test_transfer_distance():
    shift = np.array([[1.0, 0.0, 3.0], [0.0, 1.0, 4.0], [0.0, 0.0, 1.0]])
    pts = np.array([[0.0, 0.0], [10.0, 5.0]])
    assert transfer_distance(shift, np.eye(3), pts) == pytest.approx(5.0)
    assert transfer_distance(np.eye(3), np.eye(3), pts) == 0.0
