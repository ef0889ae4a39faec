"""Teaching a route: an observer of a driven run that takes key images and writes the route.

Whoever drives (a person at the keyboard, a ROS 2 teleop, the simulator's path driver), the
teacher sees every step: the image, the command the wheels carried out (its odometry) and, in
simulation, the true pose. Each frame is registered to the last key; a new key is taken when
the last one covers less than ``min_overlap`` of the view, when fewer than
``min_inlier_fraction`` of the matches are inliers, when the registration fails, or at the
latest after ``max_distance_m`` or ``max_turn_deg`` of odometry (:func:`key_reason`). When the
frame that calls for a key cannot itself be registered, the last frame that could becomes the
key, so that consecutive keys always overlap.

Each frame registered to a key gives, with its odometry, the plane (``n / d``, 1/m, the key's
camera frame) its homography was fitted on (:func:`plane_from_motion`). A scene of several
surfaces gives several: the key keeps each plane that enough frames agree on
(:func:`cluster_planes`), the most seen first, so that a repeat can tell which surface a
registration is of. A key whose frames did not translate takes its neighbour's planes, seen from
its pose.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from hbvs.config.route import KeyRule
from hbvs.core.camera import Camera
from hbvs.core.errors import GeometryError, InputError
from hbvs.core.geometry import Pose, euclidean_homography, pixel_homography, wrap_angle
from hbvs.core.unicycle import integrate_unicycle
from hbvs.route.folder import KEYS_DIR, Key, Route, key_image_name, write_route
from hbvs.route.geometry import (
    check_plane,
    image_overlap,
    plane_from_motion,
    plane_seen_from,
    relative_pose,
)
from hbvs.route.sensor import Registrar
from hbvs.runtime.step import RunInfo, Step


def key_reason(
    rule: KeyRule,
    valid: bool,
    overlap: float,
    inlier_fraction: float,
    distance_m: float,
    turn_rad: float,
) -> str:
    """Why a new key is due (``""`` when none is): ``lost``, ``overlap``, ``inliers``,
    ``distance`` or ``turn``, checked in that order.
    """
    if not valid:
        return "lost"
    if overlap < rule.min_overlap:
        return "overlap"
    if inlier_fraction < rule.min_inlier_fraction:
        return "inliers"
    if distance_m >= rule.max_distance_m:
        return "distance"
    if abs(turn_rad) >= math.radians(rule.max_turn_deg):
        return "turn"
    return ""


@dataclass
class _Frame:
    step: Step
    odometry: Pose
    s_m: float
    H: np.ndarray | None  # pixel homography from the last key to this frame


@dataclass
class _Taking:
    key: Key
    view: Any
    planes: list[tuple[np.ndarray, float]] = field(default_factory=list)


#: Frames that moved less than this from their key give too noisy a plane to cluster (m).
CLUSTER_BASELINE_M = 0.03


def cluster_planes(
    estimates: list[tuple[np.ndarray, float]], tolerance: float = 0.15, min_share: float = 0.15
) -> tuple[np.ndarray, ...]:
    """The distinct planes among per-frame estimates ``(m, baseline_m)``, the most supported
    first: each the component-wise median of its members.

    Estimates from baselines under :data:`CLUSTER_BASELINE_M` are used only when there are no
    others. An estimate joins the first cluster whose median is within ``tolerance`` of it
    (relative to the larger of the two sizes); clusters with fewer than ``min_share`` of the
    estimates (or fewer than 3, or a quarter, whichever is less) are dropped, the largest
    always kept.
    """
    long = [m for m, b in estimates if b >= CLUSTER_BASELINE_M]
    pool = long or [m for m, _ in estimates]
    clusters: list[list[np.ndarray]] = []
    for m in pool:
        for c in clusters:
            centre = np.median(np.array(c), axis=0)
            size = max(float(np.linalg.norm(centre)), float(np.linalg.norm(m)))
            if float(np.linalg.norm(m - centre)) <= tolerance * size:
                c.append(m)
                break
        else:
            clusters.append([m])
    clusters.sort(key=len, reverse=True)
    needed = max(min(3, max(1, len(pool) // 4)), min_share * len(pool))
    kept = [c for c in clusters if len(c) >= needed] or clusters[:1]
    return tuple(np.median(np.array(c), axis=0) for c in kept)


class Teacher:
    """Takes key images as a run goes and writes the route folder when it ends.

    Parameters
    ----------
    folder : pathlib.Path
        The route folder (already claimed): key images go to ``keys/``, ``route.json`` and
        ``camera.yaml`` at the end.
    camera : Camera
        The camera (its calibration is saved with the route).
    rule : KeyRule
        When a key is due.
    registrar : Registrar
        Registers frames to keys.
    period_s : float
        The loop's period: each step's carried-out command moves the odometry this long.
    source : Mapping
        How the route was taught, for ``route.json``.
    """

    def __init__(
        self,
        folder: Path,
        camera: Camera,
        rule: KeyRule,
        registrar: Registrar,
        period_s: float,
        source: Mapping[str, Any],
    ) -> None:
        self.folder = Path(folder)
        self.camera = camera
        self.rule = rule
        self.registrar = registrar
        self.period_s = period_s
        self.source = dict(source)
        self.keys: list[Key] = []
        self.path: list[tuple[float, float, float]] = []
        self.truth: list[tuple[float, float, float]] = []
        self._odometry = Pose(0.0, 0.0, 0.0)
        self._s = 0.0
        self._taking: _Taking | None = None
        self._candidate: _Frame | None = None
        self._last: _Frame | None = None
        self._planes: list[tuple[np.ndarray, ...]] = []
        self._key_k = -1
        self.t_end = 0.0
        self.route: Route | None = None

    @property
    def odometry(self) -> Pose | None:
        """The odometry at the last step seen, the pose of its frame in the route's frame
        (metres, radians; unwrapped heading); ``None`` before the first step.
        """
        return Pose(*self.path[-1]) if self.path else None

    def start(self, run: RunInfo) -> None:
        """The run begins (the keys' folder is made with the first key image)."""

    def step(self, step: Step) -> None:
        """One step: register, take a key if one is due, carry the odometry on."""
        self.see(step)

    def see(self, step: Step, odometry: Pose | None = None) -> None:
        """One frame: register it, take a key if one is due.

        Parameters
        ----------
        step : Step
            The frame's step (its time, image, carried-out command, truth).
        odometry : Pose, optional
            The frame's pose in the route's frame, when a recording's odometry knows it
            (metres, radians, heading unwrapped along the drive). Without it the pose is carried
            on from the previous step by its carried-out command over ``period_s``.
        """
        if odometry is not None:
            if self.path:
                self._s += math.hypot(odometry.x - self._odometry.x, odometry.z - self._odometry.z)
            self._odometry = odometry
        frame = _Frame(step, self._odometry, self._s, None)
        if step.truth is not None:
            self.truth.append((step.truth.x, step.truth.z, step.truth.phi))
        self.path.append((frame.odometry.x, frame.odometry.z, frame.odometry.phi))
        self.t_end = step.t
        if self._taking is None:
            self._take(frame, "start")
        else:
            self._consider(frame)
        self._last = frame
        v, w = step.applied
        if odometry is None and math.isfinite(v) and math.isfinite(w):
            moved = integrate_unicycle(self._odometry, v, w, self.period_s)
            self._s += math.hypot(moved.x - self._odometry.x, moved.z - self._odometry.z)
            # unwrapped heading along the path
            self._odometry = Pose(moved.x, moved.z, self._odometry.phi + w * self.period_s)

    def _consider(self, frame: _Frame) -> None:
        taking = self._taking
        assert taking is not None
        m = self.registrar.register(taking.view, frame.step)
        cam = self.camera
        overlap, fraction = 0.0, 0.0
        if m.valid and m.H is not None:
            frame.H = pixel_homography(m.H, cam.principal_point)
            overlap = image_overlap(frame.H, cam.width, cam.height)
            fraction = m.inliers / m.matches if m.matches > 0 else 1.0
            rel = relative_pose(taking.key.pose, frame.odometry)
            try:
                M = euclidean_homography(frame.H, cam.K)
                taking.planes.append((plane_from_motion(M, rel), math.hypot(rel.x, rel.z)))
            except GeometryError:
                pass
        key = taking.key
        reason = key_reason(
            self.rule,
            m.valid,
            overlap,
            fraction,
            math.hypot(frame.odometry.x - key.pose.x, frame.odometry.z - key.pose.z),
            float(wrap_angle(frame.odometry.phi - key.pose.phi)),
        )
        if not reason:
            self._candidate = frame
            return
        if frame.H is None and self._candidate is not None:
            frame = self._candidate  # the last frame that registered: keys must overlap
        self._take(frame, reason)

    def _take(self, frame: _Frame, reason: str) -> None:
        step = frame.step
        index = len(self.keys)
        image = None
        if step.image is not None:
            image = key_image_name(index)
            (self.folder / KEYS_DIR).mkdir(parents=True, exist_ok=True)
            if not cv2.imwrite(str(self.folder / image), step.image):
                raise InputError(f"cannot write the key image {self.folder / image}")
        if self._taking is not None:
            self._planes.append(cluster_planes(self._taking.planes))
        key = Key(
            index=index,
            pose=frame.odometry,
            s_m=frame.s_m,
            image=image,
            H_from_previous=frame.H,
            reason=reason,
            truth=step.truth,
        )
        self.keys.append(key)
        self._key_k = step.k
        self._taking = _Taking(key, self.registrar.view(step))
        self._candidate = None

    def close(self) -> None:
        """The run ended: the last frame is the last key; planes are settled; the route is
        written (a route of one key, with nothing taught, is not).
        """
        if self._last is not None and self.keys and self._last.step.k != self._key_k:
            if self._taking is not None:
                m = self.registrar.register(self._taking.view, self._last.step)
                if m.valid and m.H is not None:
                    self._last.H = pixel_homography(m.H, self.camera.principal_point)
            self._take(self._last, "end")
        if self._taking is not None:
            self._planes.append(cluster_planes(self._taking.planes))
            self._taking = None
        if len(self.keys) < 2:
            return
        keys = settle_planes(self.keys, self._planes)
        truth = np.array(self.truth) if len(self.truth) == len(self.path) else None
        self.route = Route(
            keys=tuple(keys),
            path=np.array(self.path),
            camera=self.camera,
            source=self.source,
            teach_time_s=self.t_end,
            path_truth=truth,
            folder=self.folder,
        )
        write_route(self.folder, self.route)


def settle_planes(keys: list[Key], planes: list[tuple[np.ndarray, ...]]) -> list[Key]:
    """The keys with their planes: each its own where it has some, else its neighbour's seen
    from its pose (forward, then backward); keys with no plane anywhere keep none.
    """
    found = list(planes) + [()] * (len(keys) - len(planes))
    for i in range(1, len(keys)):
        if not found[i] and found[i - 1]:
            found[i] = _carried(found[i - 1], keys[i - 1].pose, keys[i].pose)
    for i in range(len(keys) - 2, -1, -1):
        if not found[i] and found[i + 1]:
            found[i] = _carried(found[i + 1], keys[i + 1].pose, keys[i].pose)
    return [replace(k, planes=p) for k, p in zip(keys, found, strict=True)]


def _carried(planes: tuple[np.ndarray, ...], a: Pose, b: Pose) -> tuple[np.ndarray, ...]:
    out = []
    for m in planes:
        try:
            out.append(check_plane(plane_seen_from(m, relative_pose(a, b))))
        except GeometryError:
            continue
    return tuple(out)
