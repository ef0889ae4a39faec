"""Frames, the planar-motion homography and its decomposition, epipoles (pure functions).

Conventions (see ``docs/conventions.md``):

- World frame = camera frame at the target pose. Camera axes: x right, y down, z forward.
- State ``(x, z, phi)``: camera centre ``p = (x, 0, z)`` in metres, heading ``phi`` in radians;
  ``phi > 0`` is a turn to the left (counter-clockwise seen from above).
- World to camera: ``X_c = R(phi) (X_w - p)``.
- Scene plane ``n . X_w = d`` (unit normal ``n = (n_x, 0, n_z)``, ``d > 0`` metres ahead).
- ``H`` maps target-image pixels to current-image pixels, ``x_cur ~ H x_target``:
  ``H = K R(phi) (I - p n^T / d) K^-1``. In the seed report's notation
  ``H = K R (I + c n^T / d_pi) K^-1`` this is ``c = p`` and ``n_Z / d_pi = -n_z / d``.

Everything here is numpy in, numpy (or float) out, with no I/O and no state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hbvs.core.errors import GeometryError

#: Translation below which two camera centres count as coincident (metres, or scaled units).
COINCIDENT_TOL = 1e-12


class Pose(NamedTuple):
    """Planar robot (camera) pose in the target frame.

    Attributes
    ----------
    x : float
        Lateral position of the camera centre, metres (positive to the right of the target view).
    z : float
        Longitudinal position, metres (positive forward along the target optical axis).
    phi : float
        Heading, radians, positive counter-clockwise seen from above (a left turn).
    """

    x: float
    z: float
    phi: float

    @classmethod
    def from_degrees(cls, x: float, z: float, phi_deg: float) -> Pose:
        """Build a pose from metres and a heading in degrees."""
        return cls(float(x), float(z), math.radians(phi_deg))


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (radians, scalar or array) to the interval ``[-pi, pi)``."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def quaternion_yaw(w: float, x: float, y: float, z: float) -> float:
    """The yaw (rotation about ``z``, counter-clockwise, radians) of a unit quaternion."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def rotation(phi: float) -> np.ndarray:
    """Rotation ``R(phi)`` from world (target-camera) to current-camera axes, report (3.2).

    Parameters
    ----------
    phi : float
        Heading, radians.

    Returns
    -------
    numpy.ndarray
        ``[[cos, 0, sin], [0, 1, 0], [-sin, 0, cos]]``, shape (3, 3).
    """
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def intrinsic_matrix(fx: float, fy: float, cx: float, cy: float, skew: float = 0.0) -> np.ndarray:
    """Camera matrix ``K`` (pixels), report (3.2)."""
    return np.array([[fx, skew, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def plane_normal(tilt: float = 0.0) -> np.ndarray:
    """Unit normal ``(sin(tilt), 0, cos(tilt))`` of a vertical wall turned by ``tilt`` radians.

    ``tilt = 0`` is a wall facing the target camera squarely (fronto-parallel).
    """
    return np.array([math.sin(tilt), 0.0, math.cos(tilt)])


def check_matrix(H: np.ndarray, name: str = "H") -> np.ndarray:
    """Return ``H`` as a finite float (3, 3) array or raise :class:`GeometryError`."""
    H = np.asarray(H, dtype=float)
    if H.shape != (3, 3):
        raise GeometryError(f"{name} must be a 3x3 matrix, got shape {H.shape}")
    if not np.all(np.isfinite(H)):
        raise GeometryError(f"{name} has non-finite entries")
    return H


def homography_from_pose(
    pose: Pose, K: np.ndarray, distance: float, normal: np.ndarray | None = None
) -> np.ndarray:
    """Closed-form pixel homography ``H_cur_from_target`` of a pose, for a plane.

    Parameters
    ----------
    pose : Pose
        Current camera pose in the target frame (metres, radians).
    K : numpy.ndarray
        Camera matrix, pixels, shape (3, 3).
    distance : float
        Distance ``d > 0`` of the plane from the target camera centre, metres.
    normal : numpy.ndarray, optional
        Unit plane normal in the target frame; default ``(0, 0, 1)`` (facing the camera).

    Returns
    -------
    numpy.ndarray
        ``K R(phi) (I - p n^T / d) K^-1``, shape (3, 3), not normalised.
    """
    if distance <= 0:
        raise GeometryError(f"plane distance must be positive, got {distance}")
    n = plane_normal(0.0) if normal is None else np.asarray(normal, dtype=float)
    p = np.array([pose.x, 0.0, pose.z])
    K = check_matrix(K, "K")
    euclidean = rotation(pose.phi) @ (np.eye(3) - np.outer(p, n) / distance)
    return K @ euclidean @ np.linalg.inv(K)


def centring_matrix(principal_point: tuple[float, float]) -> np.ndarray:
    """Translation ``T`` that moves the principal point ``(x0, y0)`` (pixels) to the origin."""
    x0, y0 = principal_point
    return np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])


def centre_homography(H: np.ndarray, principal_point: tuple[float, float]) -> np.ndarray:
    """Express a pixel homography in principal-point-centred pixels: ``T H T^-1``."""
    T = centring_matrix(principal_point)
    return T @ check_matrix(H) @ np.linalg.inv(T)


def uncentre_homography(H_centred: np.ndarray, principal_point: tuple[float, float]) -> np.ndarray:
    """Inverse of :func:`centre_homography`: ``T^-1 H_c T``."""
    T = centring_matrix(principal_point)
    return np.linalg.inv(T) @ check_matrix(H_centred) @ T


def scale_by(H: np.ndarray, row: int, col: int) -> np.ndarray:
    """Divide ``H`` by its entry ``[row, col]`` (0-based); raise if that entry is zero."""
    H = check_matrix(H)
    pivot = H[row, col]
    if abs(pivot) < 1e-300 * max(1.0, float(np.abs(H).max())):
        raise GeometryError(f"cannot scale the homography by its entry [{row}][{col}]: it is zero")
    return H / pivot


def normalise_homography(H_pixels: np.ndarray, principal_point: tuple[float, float]) -> np.ndarray:
    """Pixel homography -> the controller's form: centred on the principal point, ``h22 = 1``.

    The seed's outputs are ``h13 = result[0, 2]`` (pixels) and ``h33 = result[2, 2]``.
    """
    return scale_by(centre_homography(H_pixels, principal_point), 1, 1)


def pixel_homography(H_normalised: np.ndarray, principal_point: tuple[float, float]) -> np.ndarray:
    """The controller's centred homography -> pixel homography scaled so that its [2][2] is 1."""
    return scale_by(uncentre_homography(H_normalised, principal_point), 2, 2)


def outputs_from_pose(pose: Pose, alpha_x: float, nz_over_dpi: float) -> tuple[float, float]:
    """The seed's outputs ``(h13, h33)`` of a pose, report (4.4).

    Parameters
    ----------
    pose : Pose
        Camera pose, metres and radians.
    alpha_x : float
        Horizontal focal length, pixels.
    nz_over_dpi : float
        The seed's ``n_Z / d_pi`` in 1/m; ``-n_z / d`` here (``-2`` for a wall 0.5 m ahead).

    Returns
    -------
    tuple of float
        ``h13`` in (centred) pixels and the dimensionless ``h33``.
    """
    x, z, phi = pose
    s, c = math.sin(phi), math.cos(phi)
    h13 = alpha_x * (s + (x * c + z * s) * nz_over_dpi)
    h33 = c + (-x * s + z * c) * nz_over_dpi
    return h13, h33


def epipoles_from_pose(pose: Pose, alpha_x: float) -> tuple[float, float]:
    """Horizontal epipole coordinates ``(e_CX, e_TX)`` in centred pixels.

    ``e_T`` is the current camera centre seen in the target image, ``e_C`` the target camera
    centre seen in the current image. Both are ``nan`` when the two centres coincide
    (the epipoles are undefined there) and ``+-inf`` when the epipole is at infinity.
    """
    x, z, phi = pose
    if math.hypot(x, z) < COINCIDENT_TOL:
        return math.nan, math.nan
    s, c = math.sin(phi), math.cos(phi)
    return _ratio(alpha_x * (x * c + z * s), -x * s + z * c), _ratio(alpha_x * x, z)


def _ratio(num: float, den: float) -> float:
    if den == 0.0:
        return math.copysign(math.inf, num) if num != 0.0 else math.nan
    return num / den


def psi_from_pose(pose: Pose) -> float:
    """Angle ``psi = -arctan(x / z)`` (radians) of the line from target to current camera.

    ``nan`` when the two camera centres coincide.
    """
    if math.hypot(pose.x, pose.z) < COINCIDENT_TOL:
        return math.nan
    return -math.atan(_ratio(pose.x, pose.z))


def psi_from_epipole(e_tx: float, alpha_x: float) -> float:
    """``psi = -arctan(e_TX / alpha_x)`` (radians) from the target epipole (centred pixels)."""
    return -math.atan(e_tx / alpha_x)


def decoupling_matrix(h13: float, h33: float, alpha_x: float, nz_over_dpi: float) -> np.ndarray:
    """Decoupling matrix ``L`` of (4.5): ``d/dt (h13, h33) = L (v, w)``.

    ``L = [[0, alpha_x h33], [n_Z/d_pi, -h13/alpha_x]]``; units px/m, px/rad, 1/m, 1/rad.
    """
    return np.array([[0.0, alpha_x * h33], [nz_over_dpi, -h13 / alpha_x]])


def decoupling_inverse(h13: float, h33: float, alpha_x: float, nz_over_dpi: float) -> np.ndarray:
    """The matrix of law (4.7), ``L^-1``; raises :class:`GeometryError` where ``L`` is singular.

    ``L^-1 = [[h13 d_pi / (alpha_x^2 h33 n_Z), d_pi / n_Z], [1 / (alpha_x h33), 0]]``.
    """
    if h33 == 0.0 or nz_over_dpi == 0.0:
        raise GeometryError("the decoupling matrix is singular (h33 = 0 or n_Z/d_pi = 0)")
    return np.array(
        [
            [h13 / (alpha_x**2 * h33 * nz_over_dpi), 1.0 / nz_over_dpi],
            [1.0 / (alpha_x * h33), 0.0],
        ]
    )


@dataclass(frozen=True)
class ScaledPose:
    """Planar pose recovered from a homography, up to the plane distance.

    Attributes
    ----------
    x_over_d, z_over_d : float
        Camera centre in the target frame divided by the plane distance ``d`` (dimensionless).
    phi : float
        Heading, radians.
    """

    x_over_d: float
    z_over_d: float
    phi: float

    def in_metres(self, d_m: float) -> Pose:
        """The pose in metres for a plane distance ``d_m`` (m): ``x = x_over_d * d_m``, the same
        for ``z``; the heading as it is. The one place a scaled pose is scaled.
        """
        return Pose(self.x_over_d * d_m, self.z_over_d * d_m, self.phi)

    def epipoles(self, alpha_x: float) -> tuple[float, float]:
        """``(e_CX, e_TX)`` in centred pixels, as :func:`epipoles_from_pose`."""
        return epipoles_from_pose(Pose(self.x_over_d, self.z_over_d, self.phi), alpha_x)

    @property
    def psi(self) -> float:
        """``psi = -arctan(x / z)``, radians (``nan`` at the target)."""
        return psi_from_pose(Pose(self.x_over_d, self.z_over_d, self.phi))


def euclidean_homography(H_pixels: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``M = K^-1 H K`` scaled so that ``m22 = 1``: the homography in normalised coordinates."""
    K = check_matrix(K, "K")
    return scale_by(np.linalg.inv(K) @ check_matrix(H_pixels) @ K, 1, 1)


def decompose_planar(M: np.ndarray, normal_ratio: float = 0.0) -> ScaledPose:
    """Planar-motion decomposition of a Euclidean homography with a known plane orientation.

    Solves ``M = R(phi) + t n^T`` for ``phi`` and ``t = -R(phi) p / d`` given the ratio
    ``r = n_x / n_z`` of the plane normal, in closed form (two linear equations in
    ``cos(phi)``, ``sin(phi)``). For a fronto-parallel wall (``r = 0``) this is
    ``phi = atan2(-m31, m11)``, ``a = cos(phi) (m13 - sin(phi)) - sin(phi) (m33 - cos(phi))``, ...
    as on the conventions page.

    Parameters
    ----------
    M : numpy.ndarray
        ``K^-1 H K`` scaled so that ``m22 = 1`` (see :func:`euclidean_homography`), shape (3, 3).
    normal_ratio : float
        ``n_x / n_z`` of the plane normal in the target frame (0 for a wall facing the target).

    Returns
    -------
    ScaledPose
        ``x/d``, ``z/d`` and ``phi`` of the current camera.
    """
    M = check_matrix(M, "M")
    r = float(normal_ratio)
    A = np.array([[1.0, -r], [r, 1.0]])
    rhs = np.array([M[0, 0] - r * M[0, 2], r * M[2, 2] - M[2, 0]])
    c, s = np.linalg.solve(A, rhs)
    norm = math.hypot(c, s)
    if norm < 1e-9:
        raise GeometryError("homography is not a planar motion: its rotation part vanishes")
    c, s = c / norm, s / norm
    phi = math.atan2(s, c)
    nz = 1.0 / math.sqrt(1.0 + r * r)
    t1 = (M[0, 2] - s) / nz
    t3 = (M[2, 2] - c) / nz
    # p / d = -R^T t, with R^T = [[c, 0, -s], [0, 1, 0], [s, 0, c]].
    return ScaledPose(x_over_d=-(c * t1 - s * t3), z_over_d=-(s * t1 + c * t3), phi=phi)


def transfer_points(H: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Map N x 2 pixel points through a homography (``x' ~ H x``); returns N x 2."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise GeometryError(f"points must be an N x 2 array, got shape {pts.shape}")
    hom = np.column_stack([pts, np.ones(len(pts))]) @ check_matrix(H).T
    return hom[:, :2] / hom[:, 2:3]


def normal_candidates(M: np.ndarray) -> list[tuple[float, float]]:
    """The (up to two) planar-motion solutions ``(phi, n_x / n_z)`` of a Euclidean homography.

    The x-z block of ``M - R(phi)`` has rank one, which gives
    ``A cos(phi) + B sin(phi) = C`` with ``A = m11 + m33``, ``B = m13 - m31``,
    ``C = 1 + m11 m33 - m13 m31``: two roots ``phi = atan2(B, A) +- acos(C / sqrt(A^2 + B^2))``.
    Each root gives a normal ratio ``r = n_x / n_z``. The true normal stays the same as the robot
    moves; the spurious one changes with the translation. Without translation (a pure turn)
    the roots coincide and the normal is undefined: an empty list is returned.
    """
    M = check_matrix(M, "M")
    A = M[0, 0] + M[2, 2]
    B = M[0, 2] - M[2, 0]
    C = 1.0 + M[0, 0] * M[2, 2] - M[0, 2] * M[2, 0]
    rho = math.hypot(A, B)
    if rho < 1e-12:
        return []
    ratio = C / rho
    if ratio >= 1.0 - 1e-12:
        return []
    half = math.acos(max(-1.0, ratio))
    base = math.atan2(B, A)
    out = []
    for phi in (base + half, base - half):
        c, s = math.cos(phi), math.sin(phi)
        # r = (m11 - c) / (m13 - s) = (m31 + s) / (m33 - c): use the better-conditioned pair
        d1, d2 = M[0, 2] - s, M[2, 2] - c
        r = (M[0, 0] - c) / d1 if abs(d1) >= abs(d2) else (M[2, 0] + s) / d2
        out.append((float(wrap_angle(phi)), float(r)))
    return out


def transfer_distance(H_a: np.ndarray, H_b: np.ndarray, points: np.ndarray) -> float:
    """Mean distance (pixels) between ``points`` transferred by two homographies.

    The usual way to compare homographies: with the image corners as ``points`` it is the mean
    corner transfer error of ``H_a`` against ``H_b``.
    """
    return float(
        np.linalg.norm(transfer_points(H_a, points) - transfer_points(H_b, points), axis=1).mean()
    )


def target_bearing(pose: ScaledPose) -> float:
    """Bearing (radians, positive to the right) of the target's centre in the current view.

    The target's centre is the wall point on the target camera's optical axis, ``(0, 0, 1)`` in
    units of the wall distance for a wall facing the target; ``pose`` is the current camera's
    pose up to that distance.
    """
    dx, dz = -pose.x_over_d, 1.0 - pose.z_over_d
    c, s = math.cos(pose.phi), math.sin(pose.phi)
    return math.atan2(c * dx + s * dz, -s * dx + c * dz)
