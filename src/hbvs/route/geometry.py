"""The geometry of a route: poses between key frames, a key's plane, where a camera is.

Frames (``docs/conventions.md``): a pose ``(x, z, phi)`` is a camera centre ``p = (x, 0, z)`` and
a heading in some frame; a point ``X`` of that frame is ``R(phi) (X - p)`` in the camera's own
axes. A route's poses are in one route frame (its first pose's odometry frame). A key's scene
plane ``n . X = d`` in the key's camera frame is stored as ``m = n / d`` (1/m), so that the pixel
homography from the key image to a camera at pose ``(p, phi)`` in the key's frame is
``H = K R(phi) (I - p m^T) K^-1``: one equation gives the plane from a known motion (teaching),
and the same equation gives the motion from a known plane (repeating), in metres.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from hbvs.core.errors import GeometryError
from hbvs.core.geometry import Pose, rotation, wrap_angle


def relative_pose(a: Pose, b: Pose) -> Pose:
    """Pose ``b`` in the camera frame of pose ``a`` (both in one frame), metres and radians."""
    dx, dz = b.x - a.x, b.z - a.z
    c, s = math.cos(a.phi), math.sin(a.phi)
    return Pose(c * dx + s * dz, -s * dx + c * dz, float(wrap_angle(b.phi - a.phi)))


def compose(a: Pose, rel: Pose) -> Pose:
    """The pose that is ``rel`` in the frame of pose ``a``: the inverse of :func:`relative_pose`."""
    c, s = math.cos(a.phi), math.sin(a.phi)
    return Pose(
        a.x + c * rel.x - s * rel.z,
        a.z + s * rel.x + c * rel.z,
        float(wrap_angle(a.phi + rel.phi)),
    )


def euclidean(H_centred: np.ndarray, alpha_x: float, alpha_y: float) -> np.ndarray:
    """``M = Kc^-1 H Kc`` of a principal-point-centred homography (a measurement's ``H``),
    scaled so that ``m22 = 1``; ``Kc = diag(alpha_x, alpha_y, 1)``.
    """
    Kc = np.diag([alpha_x, alpha_y, 1.0])
    M = np.linalg.inv(Kc) @ np.asarray(H_centred, dtype=float) @ Kc
    if not np.all(np.isfinite(M)) or abs(M[1, 1]) < 1e-12:
        raise GeometryError("the homography cannot be normalised (m22 = 0)")
    return M / M[1, 1]


def plane_from_motion(M: np.ndarray, rel: Pose) -> np.ndarray:
    """A key's plane ``m = n / d`` (1/m, key frame) from the homography to a camera at ``rel``.

    Solves ``R(phi)^T M - I = -p m^T`` for ``m`` by least squares over its nine entries. Any
    plane: a wall (``m_y = 0``), the floor (``m = (0, 1 / h, 0)``, y down) or between. The
    motion must translate: a turn on the spot says nothing of the plane.

    Raises
    ------
    GeometryError
        The translation is under 1 cm, or the result is no plane (:func:`check_plane`).
    """
    p = np.array([rel.x, 0.0, rel.z])
    if np.linalg.norm(p) < 0.01:
        raise GeometryError("the key cameras are less than 1 cm apart: no plane from a turn")
    A = rotation(rel.phi).T @ np.asarray(M, dtype=float) - np.eye(3)
    return check_plane(-(p @ A) / float(p @ p))


def check_plane(m: np.ndarray) -> np.ndarray:
    """``m`` if it is a plane a pose can be had from: finite, nearer than 1 km (``|m| >= 1e-3``
    /m) and not through the camera (``|m| <= 100`` /m), else :class:`GeometryError`.
    """
    m = np.asarray(m, dtype=float)
    if m.shape != (3,) or not np.all(np.isfinite(m)):
        raise GeometryError("a plane is three finite numbers (n / d, 1/m)")
    size = float(np.linalg.norm(m))
    if not 1e-3 <= size <= 100.0:
        raise GeometryError(f"the plane n/d has size {size:.3g} /m: not a plane in view")
    return m


def plane_seen_from(m: np.ndarray, rel: Pose) -> np.ndarray:
    """The plane ``m`` of one camera as seen by a camera at ``rel`` in its frame:
    ``m' = R(phi) m / (1 - m . p)``.
    """
    p = np.array([rel.x, 0.0, rel.z])
    scale = 1.0 - float(np.dot(m, p))
    if scale <= 1e-6:
        raise GeometryError("the other camera is at or beyond the plane")
    return rotation(rel.phi) @ np.asarray(m, dtype=float) / scale


def pose_from_homography(M: np.ndarray, m: np.ndarray) -> Pose:
    """The camera's pose in the key's frame (metres) from ``M`` and the key's plane ``m``.

    ``M = R(phi) - t m^T`` with ``t = R(phi) p``: the rows of ``M`` that planar motion moves
    (x and z) are six equations, linear in ``(cos(phi), sin(phi), t_x, t_z)``; solved by least
    squares, the rotation normalised, ``t`` solved again for that rotation, ``p = R^T t``.
    Walls, the floor and planes between are all one case.

    Raises
    ------
    GeometryError
        The plane is unusable or the equations do not fix the pose.
    """
    m = check_plane(m)
    M = np.asarray(M, dtype=float)
    m0, m1, m2 = m
    # unknowns (c, s, tx, tz); M = R - t m^T
    A = np.array(
        [
            [1.0, 0.0, -m0, 0.0],  # M00 = c - tx m0
            [0.0, 0.0, -m1, 0.0],  # M01 = -tx m1
            [0.0, 1.0, -m2, 0.0],  # M02 = s - tx m2
            [0.0, -1.0, 0.0, -m0],  # M20 = -s - tz m0
            [0.0, 0.0, 0.0, -m1],  # M21 = -tz m1
            [1.0, 0.0, 0.0, -m2],  # M22 = c - tz m2
        ]
    )
    b = np.array([M[0, 0], M[0, 1], M[0, 2], M[2, 0], M[2, 1], M[2, 2]])
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    c, s = sol[0], sol[1]
    norm = math.hypot(c, s)
    if norm < 1e-6 or np.linalg.matrix_rank(A) < 4:
        raise GeometryError("the homography and the plane do not fix a planar pose")
    c, s = c / norm, s / norm
    # t again, with the rotation fixed: tx from row 0, tz from row 2
    mm = float(m @ m)
    tx = float(np.dot([c - M[0, 0], -M[0, 1], s - M[0, 2]], m)) / mm
    tz = float(np.dot([-s - M[2, 0], -M[2, 1], c - M[2, 2]], m)) / mm
    # p = R^T t, R^T = [[c, 0, -s], [0, 1, 0], [s, 0, c]]
    return Pose(c * tx - s * tz, s * tx + c * tz, math.atan2(s, c))


def image_overlap(H: np.ndarray, width: int, height: int) -> float:
    """The share of the current image that the key image covers, through ``H`` (pixels,
    key to current): the area of the key's frame mapped by ``H`` and clipped to the image,
    over the image's area; 0 when the mapped frame folds or passes behind the camera.
    """
    corners = np.array([[0, 0], [width, 0], [width, height], [0, height]], float)
    hom = np.column_stack([corners, np.ones(4)]) @ np.asarray(H, float).T
    if np.any(hom[:, 2] <= 1e-9):
        return 0.0
    mapped = (hom[:, :2] / hom[:, 2:3]).astype(np.float32)
    if cv2.contourArea(mapped, oriented=True) <= 0 or not cv2.isContourConvex(mapped):
        return 0.0
    area, _ = cv2.intersectConvexConvex(mapped, corners.astype(np.float32))
    return float(area) / float(width * height)


def path_lengths(xz: np.ndarray) -> np.ndarray:
    """Arc length (m) at each point of a polyline (N x 2 metres), from 0."""
    xz = np.asarray(xz, dtype=float)
    steps = np.linalg.norm(np.diff(xz, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def project_on_path(
    xz: np.ndarray, s: np.ndarray, point: tuple[float, float], lo: float, hi: float
) -> tuple[float, float, int]:
    """The nearest point of a polyline to ``point`` among arc lengths ``[lo, hi]``.

    Searching only a window of arc length keeps a route that crosses itself from being
    shortcut: the projection moves along the route, never jumps to a crossing branch.

    Returns
    -------
    tuple
        ``(arc length, signed distance, segment index)``: metres along the route, metres to the
        left of it (positive left of the direction of travel), and the segment it falls on.
    """
    q = np.asarray(point, dtype=float)
    first = max(0, int(np.searchsorted(s, lo, side="right")) - 1)
    last = min(len(s) - 1, int(np.searchsorted(s, hi, side="left")))
    last = max(last, first + 1)
    a, b = xz[first:last], xz[first + 1 : last + 1]
    ab = b - a
    length2 = np.maximum((ab**2).sum(axis=1), 1e-18)
    u = np.clip(((q - a) * ab).sum(axis=1) / length2, 0.0, 1.0)
    foot = a + u[:, None] * ab
    dist = np.linalg.norm(foot - q, axis=1)
    k = int(np.argmin(dist))
    seg = first + k
    along = float(s[seg] + u[k] * math.sqrt(length2[k]))
    # the left of a direction of travel (dx, dz) is (-dz, dx): facing +z, left is -x
    dx, dz = ab[k]
    cross = dx * (q[1] - a[k][1]) - dz * (q[0] - a[k][0])
    side = math.copysign(1.0, cross) if cross != 0 else 0.0
    return along, side * float(dist[k]), seg


def track(
    xz: np.ndarray, points: np.ndarray, back_m: float = 0.05, ahead_m: float = 0.3
) -> tuple[np.ndarray, np.ndarray]:
    """Place and signed cross-track distance (m) of each of a sequence of points along a path.

    Each point is projected within ``[place - back_m, place + ahead_m]`` of the previous
    point's place, so that the place moves along the path with the points and a path that
    crosses itself cannot be shortcut (the cross-track error of a repeat is measured so).
    """
    s = path_lengths(xz)
    place, along, cross = 0.0, [], []
    for q in np.asarray(points, dtype=float).reshape(-1, 2):
        place, c, _ = project_on_path(
            xz, s, (float(q[0]), float(q[1])), place - back_m, place + ahead_m
        )
        along.append(place)
        cross.append(c)
    return np.array(along), np.array(cross)


def point_at(xz: np.ndarray, s: np.ndarray, along: float) -> np.ndarray:
    """The point of a polyline at arc length ``along`` (clamped to its ends), metres."""
    along = float(np.clip(along, s[0], s[-1]))
    k = min(len(s) - 2, max(0, int(np.searchsorted(s, along, side="right")) - 1))
    span = s[k + 1] - s[k]
    u = 0.0 if span <= 0 else (along - s[k]) / span
    return xz[k] + u * (xz[k + 1] - xz[k])


def heading_of(direction: np.ndarray) -> float:
    """The heading (radians) of a camera that looks along ``direction = (dx, dz)``:
    forward is ``(-sin(phi), cos(phi))``.
    """
    return math.atan2(-float(direction[0]), float(direction[1]))
