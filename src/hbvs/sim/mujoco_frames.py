"""Frames of the MuJoCo world, its wheels, and the MJCF text both need.

Frames. The target frame (x right, y down, z ahead, origin the target camera's centre) maps to
MuJoCo's world frame (X ahead, Y left, Z up, the floor at ``Z = 0``) by
``(X, Y, Z) = (z, -x, h - y)``, with ``h`` the camera's height above the floor: a rotation, so
handedness is kept. A robot pose ``(x, z, phi)`` is the camera at ``(z, -x, h)`` with yaw
``phi`` about ``+Z`` (``phi > 0`` turns left in both frames).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from hbvs.core.errors import ConfigError
from hbvs.robot.diffdrive import DiffDrive


def to_mujoco(p: np.ndarray, height_m: float) -> np.ndarray:
    """Target-frame points (N x 3 or 3, metres) in MuJoCo's world frame (floor at ``Z = 0``)."""
    p = np.asarray(p, dtype=float)
    return np.stack([p[..., 2], -p[..., 0], height_m - p[..., 1]], axis=-1)


def camera_quat(phi: float) -> np.ndarray:
    """MuJoCo quaternion ``(w, x, y, z)`` of a camera with yaw ``phi`` (rad) looking level."""
    c, s = math.cos(phi), math.sin(phi)
    right, up, back = np.array([s, -c, 0.0]), np.array([0.0, 0.0, 1.0]), np.array([-c, -s, 0.0])
    return _mat_to_quat(np.column_stack([right, up, back]))


def yaw_quat(phi: float) -> np.ndarray:
    """MuJoCo quaternion ``(w, x, y, z)`` of a yaw ``phi`` (rad) about ``+Z``."""
    return np.array([math.cos(phi / 2), 0.0, 0.0, math.sin(phi / 2)])


def _mat_to_quat(R: np.ndarray) -> np.ndarray:
    """A rotation matrix as a unit quaternion ``(w, x, y, z)`` (Shepperd's method)."""
    t = np.trace(R)
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    return q / np.linalg.norm(q) * (1.0 if q[0] >= 0 else -1.0)


def mjcf(values: object) -> str:
    """Numbers as MJCF text."""
    arr = np.atleast_1d(np.asarray(values, dtype=float)).ravel()
    return " ".join(format(float(v), ".9g") for v in arr)


def matte_material(asset: ET.Element, name: str, **attrs: str) -> str:
    """A material of texture ``name`` with no highlight or reflection, into the MJCF
    ``asset`` element; its name.
    """
    ET.SubElement(
        asset,
        "material",
        name=name,
        texture=name,
        specular="0",
        shininess="0",
        reflectance="0",
        **attrs,
    )
    return name


@dataclass(frozen=True)
class Wheels:
    """The physical wheels: radii (m) and the axle (m); unequal or scaled radii make the robot
    move unlike its odometry, as worn or slipping wheels do.
    """

    left_m: float
    right_m: float
    axle_m: float

    @classmethod
    def of(cls, robot: DiffDrive, scale: float = 0.0, drift_rad_m: float = 0.0) -> Wheels:
        """Wheels that move ``1 + scale`` times the odometry's distance and turn
        ``drift_rad_m`` rad more each metre (the kinematic world's slip faults, made physical).
        """
        mean = robot.wheel_radius_m * (1.0 + scale)
        eps = 0.5 * drift_rad_m * robot.axle_m
        if not 0.0 <= abs(eps) < 0.5:
            raise ConfigError("the heading drift is too large for the wheels: lower it")
        return cls(mean * (1.0 - eps), mean * (1.0 + eps), robot.axle_m)
