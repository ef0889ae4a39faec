"""Following a taught route by its key images: where the robot is, which key is ahead, how to
steer, when to hand over to the homing controller.

Each step the sensor registers the camera image to one key (:class:`RouteProgress` says which:
the key ahead, or every key while localising). With the key's plane (``n / d``, taught), the
homography gives the camera's pose in the key's frame in metres
(:func:`~hbvs.route.geometry.pose_from_homography`), and the key's taught pose puts it in the
route frame. Between good registrations the pose is carried on by the commands (odometry).

The place along the route is the projection of that pose on the taught path, searched only
within ``search_window_m`` of arc length ahead of the last place (a route that crosses itself
is never shortcut). The key ahead is the first key not yet passed by ``switch_margin_m``; keys
only advance (hysteresis), except when the route is localised anew. Steering is pure pursuit
toward the path point ``lookahead_m`` ahead, at ``speed_m_s``, turning on the spot first when
that point is more than ``turn_on_spot_deg`` off the heading; both the lateral and the heading
error to the path enter through that point. Within ``homing_distance_m`` of the end, the homing
controller (``fov_homing``) takes over on the last key with today's endgame.

Degraded modes: fewer than ``min_inliers`` (or no valid registration) -> follow odometry at
``slow_factor`` of the speed; that for ``lost_after_s`` -> stop and localise anew over all keys.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from hbvs.config.model import SimConfig
from hbvs.config.route import FollowParams
from hbvs.control.base import Command, Controller, Status
from hbvs.control.endgame import Resolution
from hbvs.control.factory import make_controller
from hbvs.core.camera import Camera
from hbvs.core.errors import GeometryError
from hbvs.core.geometry import Pose, ScaledPose, wrap_angle
from hbvs.core.measurement import Measurement
from hbvs.core.unicycle import integrate_unicycle
from hbvs.route.folder import Route
from hbvs.route.frame import POSE_FIELDS
from hbvs.route.geometry import (
    compose,
    euclidean,
    path_lengths,
    pose_from_homography,
    project_on_path,
    relative_pose,
)
from hbvs.route.progress import PHASE_CODES, Phase, RouteProgress


@dataclass
class _State:
    pose: Pose | None = None  # estimated pose now, route frame
    s: float = 0.0  # place along the route, metres
    last_t: float | None = None
    last_command: tuple[float, float] = (0.0, 0.0)
    blind_since: float | None = None
    blind_m: float = 0.0  # driven on odometry alone since the last good registration
    rejected: int = 0
    candidate: Pose | None = None  # a first placing, waiting to be confirmed
    search_turned: float = 0.0  # radians turned looking for the route
    joining: bool = False  # placed anew: the next place is found near the key, not the last
    vision_steps: int = 0
    switches: int = 0
    relocalisations: int = 0
    telemetry: dict[str, float] = field(default_factory=dict)


def _distance(a: Pose, b: Pose, metres_per_rad: float = 0.1) -> float:
    """How far apart two poses are: metres, with a radian of heading counted as 0.1 m."""
    turn = abs(float(wrap_angle(a.phi - b.phi)))
    return math.hypot(a.x - b.x, a.z - b.z) + metres_per_rad * turn


class RouteFollower:
    """Follow a route (see the module docstring).

    Parameters
    ----------
    route : Route
        The taught route; every key needs a plane.
    params : FollowParams
        Speeds, lookahead, switching, degraded modes.
    homing : Controller
        The controller that homes on the last key (its ``d_hat`` the last key's plane distance).
    progress : RouteProgress
        Shared with the sensor.
    alpha : tuple of float
        The camera's focal lengths ``(alpha_x, alpha_y)``, pixels.
    d_home_m : float
        The plane distance the homing controller scales its pose by, metres.
    """

    name = "route"
    telemetry_fields = (
        "key",
        "s_m",
        "cross_m",
        "heading_error_deg",
        "route_phase",
        "x_route_m",
        "z_route_m",
        "phi_route_deg",
        "vision",
    )

    def __init__(
        self,
        route: Route,
        params: FollowParams,
        homing: Controller,
        progress: RouteProgress,
        alpha: tuple[float, float],
        d_home_m: float,
    ) -> None:
        if any(not k.planes for k in route.keys):
            missing = [k.index for k in route.keys if not k.planes]
            raise GeometryError(f"keys {missing} have no plane: the route cannot be followed")
        self.route = route
        self.params = params
        self.homing = homing
        self.progress = progress
        self.alpha = alpha
        self.d_home_m = d_home_m
        self.xz = route.path[:, :2]
        self.s_path = path_lengths(self.xz)
        self.telemetry_fields = (*RouteFollower.telemetry_fields, *homing.telemetry_fields)
        self.reset()

    def reset(self) -> None:
        """Start over: localise on the whole route."""
        self.state = _State()
        self.progress.phase = Phase.LOCALISE
        self.progress.ahead = 0
        self.progress.prefer_s = None
        self.homing.reset()

    # -- where the robot is -------------------------------------------------------------

    def _seen(self, m: Measurement, predicted: Pose | None = None) -> Pose | None:
        """The pose the measurement gives (route frame, at the image's time), or ``None``.

        One pose per plane of the key: with a prediction, the one nearest it (a registration
        fits one of the surfaces the key saw, not always the same); without, the most seen.
        """
        if not m.valid or m.H is None or 0 <= m.inliers < self.params.min_inliers:
            return None
        key = self.route.keys[self.progress.measured]
        try:
            M = euclidean(m.H, *self.alpha)
        except GeometryError:
            return None
        poses = []
        for plane in key.planes:
            try:
                poses.append(compose(key.pose, pose_from_homography(M, plane)))
            except GeometryError:
                continue
        if not poses:
            return None
        if predicted is None:
            return poses[0]
        return min(poses, key=lambda q: _distance(q, predicted))

    def _predicted(self, t: float) -> Pose | None:
        st = self.state
        if st.pose is None or st.last_t is None:
            return st.pose
        return integrate_unicycle(st.pose, *st.last_command, max(0.0, t - st.last_t))

    def _agrees(self, seen: Pose, predicted: Pose, m: Measurement) -> bool:
        """Whether a registration agrees with the odometry's prediction: within the gate,
        which widens with the distance driven blind.
        """
        p = self.params
        gate = p.gate_m + p.gate_per_m * self.state.blind_m
        off = math.hypot(seen.x - predicted.x, seen.z - predicted.z)
        turn = abs(float(wrap_angle(seen.phi - predicted.phi)))
        return off <= gate and turn <= math.radians(p.gate_deg) + p.gate_per_m * self.state.blind_m

    def _place(self, pose: Pose, relocalise: bool) -> tuple[float, float, int]:
        p = self.params
        if relocalise:
            s_key = self.route.keys[self.progress.measured].s_m
            lo, hi = s_key - p.search_window_m, s_key + p.search_window_m
        else:
            lo, hi = self.state.s - 0.05, self.state.s + p.search_window_m
        return project_on_path(self.xz, self.s_path, (pose.x, pose.z), lo, hi)

    def _key_ahead(self, s: float) -> int:
        """The key ahead at ``s``: the first not passed by ``switch_margin_m``; within the
        homing distance of the end, past the keys at the end (which cannot be passed).
        """
        keys, p = self.route.keys, self.params
        s_end = self.s_path[-1]
        at_end = s_end - s <= p.homing_distance_m
        j = self.progress.ahead
        while j < len(keys) - 1 and (
            s >= keys[j].s_m + p.switch_margin_m
            or (at_end and keys[j].s_m >= s_end - p.switch_margin_m)
        ):
            j += 1
        return j

    def _first_key_ahead(self, s: float) -> int:
        for j, key in enumerate(self.route.keys):
            if key.s_m >= s - self.params.switch_margin_m:
                return j
        return len(self.route.keys) - 1

    # -- the step -------------------------------------------------------------------------

    def update(self, measurement: Measurement) -> Command:
        """One step: place the robot on the route, choose the key ahead, steer."""
        m, st, p, progress = measurement, self.state, self.params, self.progress
        if progress.phase is Phase.HOME:
            return self._home(m)
        predicted: Pose | None = None
        if progress.phase is Phase.LOCALISE:
            placed = self._localise(m)
            if isinstance(placed, Command):
                return placed
            seen = placed
        else:
            predicted = self._predicted(m.t)
            seen = self._seen(m, predicted)
        if seen is not None and predicted is not None:
            if not self._agrees(seen, predicted, m):
                seen = None  # another surface than the key's plane, or a wrong match
                st.rejected += 1
        if seen is not None:
            # the image is latency_s old: carry the pose on to now with the last command
            pose = integrate_unicycle(seen, *st.last_command, m.latency_s)
            st.blind_since, st.blind_m = None, 0.0
            st.vision_steps += 1
        else:
            pose = predicted
            st.blind_since = m.t if st.blind_since is None else st.blind_since
            st.blind_m += abs(st.last_command[0]) * max(0.0, m.t - (st.last_t or m.t))
        st.last_t = m.t
        if pose is None:
            st.last_command = (0.0, 0.0)
            return Command.stop(Status.HOLD, m.reason or "localising on the route")
        if st.blind_since is not None and m.t - st.blind_since >= p.lost_after_s:
            st.relocalisations += 1
            st.pose, st.blind_since = None, None
            st.candidate, st.search_turned = None, 0.0
            progress.phase = Phase.LOCALISE
            progress.prefer_s = st.s
            st.last_command = (0.0, 0.0)
            return Command.stop(Status.HOLD, "lost the route: localising anew")
        s, cross, _ = self._place(pose, st.joining)
        st.pose, st.s = pose, s
        if st.joining:
            progress.ahead = self._first_key_ahead(s)
            st.joining = False
        else:
            ahead = self._key_ahead(s)
            st.switches += ahead != progress.ahead
            progress.ahead = ahead
        heading_error = float(wrap_angle(pose.phi - self.heading_at(s)))
        last = len(self.route.keys) - 1
        st.telemetry = {
            "key": float(self.route.keys[progress.ahead].index),
            "s_m": s,
            "cross_m": cross,
            "heading_error_deg": math.degrees(heading_error),
            **_pose_telemetry(pose),
            "vision": 1.0 if seen is not None else 0.0,
        }
        if progress.ahead == last and self.s_path[-1] - s <= p.homing_distance_m:
            progress.phase = Phase.HOME
            self.homing.reset()
        return self._steer(pose, s, cross, seen is not None)

    def _localise(self, m: Measurement) -> Command | Pose:
        """Where on the route is it? Two registrations that agree (the second with the first
        carried on by the motion between them) place it; with none, it turns on the spot to
        look around, one turn at most, then gives up (``lost``).
        """
        st, p, progress = self.state, self.params, self.progress
        dt = 0.0 if st.last_t is None else max(0.0, m.t - st.last_t)
        st.last_t = m.t
        seen = self._seen(m)
        moved = None
        if st.candidate is not None:
            moved = integrate_unicycle(st.candidate, *st.last_command, dt)
        st.search_turned += abs(st.last_command[1]) * dt
        if seen is not None and moved is not None and _distance(seen, moved) <= p.gate_m:
            st.candidate, st.search_turned, st.joining = None, 0.0, True
            progress.phase = Phase.FOLLOW
            return seen  # placed: followed from this step on
        st.candidate = seen
        if seen is not None:  # stand still for the confirming look
            st.last_command = (0.0, 0.0)
            return Command.stop(Status.HOLD, "localising on the route: confirming")
        if st.search_turned >= 2 * math.pi:
            st.last_command = (0.0, 0.0)
            return Command.stop(Status.LOST, "no key of the route in view after a whole turn")
        st.last_command = (0.0, p.search_turn_rate_rad_s)
        telemetry = {**st.telemetry, "route_phase": PHASE_CODES.code(Phase.LOCALISE)}
        return Command(
            0.0, p.search_turn_rate_rad_s, Status.RUNNING, "looking for the route", telemetry
        )

    def _steer(self, pose: Pose, s: float, cross: float, seen: bool) -> Command:
        """Path following: the curvature of the taught path, and a heading that closes the
        lateral error over the approach distance (45 degrees in at ``lookahead_m`` off).
        """
        p, st = self.params, self.state
        path_phi = self.heading_at(s)
        wanted = path_phi - math.atan2(cross, p.lookahead_m)
        error = float(wrap_angle(pose.phi - wanted))
        speed = p.speed_m_s * (1.0 if seen else p.slow_factor)
        if abs(error) > math.radians(p.turn_on_spot_deg):
            v = 0.0
            w = -math.copysign(min(p.max_turn_rate_rad_s, p.heading_gain * abs(error)), error)
        else:
            v = speed
            w = v * self.curvature_at(s) - p.heading_gain * error
            w = float(np.clip(w, -p.max_turn_rate_rad_s, p.max_turn_rate_rad_s))
        st.last_command = (v, w)
        telemetry = {**st.telemetry, "route_phase": PHASE_CODES.code(Phase.FOLLOW)}
        return Command(v, w, Status.RUNNING, "", telemetry)

    def heading_at(self, s: float) -> float:
        """The taught path's heading at arc length ``s``, radians (unwrapped)."""
        return float(np.interp(s, self.s_path, self.route.path[:, 2]))

    def curvature_at(self, s: float, half_m: float = 0.02) -> float:
        """The taught path's curvature at ``s`` (1/m, positive left), over ``+-half_m``."""
        lo, hi = max(0.0, s - half_m), min(self.s_path[-1], s + half_m)
        if hi - lo < 1e-6:
            return 0.0
        return (self.heading_at(hi) - self.heading_at(lo)) / (hi - lo)

    def _home(self, m: Measurement) -> Command:
        """The homing controller on the last key, its pose in units of ``d_home_m``."""
        st = self.state
        seen = self._seen(m, st.pose)
        if seen is not None:
            last = self.route.keys[-1]
            rel = relative_pose(last.pose, seen)
            d = self.d_home_m
            m = replace(m, pose_scaled=ScaledPose(rel.x / d, rel.z / d, rel.phi))
            st.pose = seen
            st.telemetry = {**st.telemetry, **_pose_telemetry(seen)}
        elif m.valid:
            m = replace(m, valid=False, reason=m.reason or "too few inliers on the last key")
        command = self.homing.update(m)
        st.last_command = (command.v, command.w)
        st.last_t = m.t
        telemetry = {**st.telemetry, **command.telemetry}
        telemetry["route_phase"] = PHASE_CODES.code(Phase.HOME)
        return replace(command, telemetry=telemetry)

    def summary_state(self) -> dict[str, Any]:
        """Keys switched, relocalisations, steps with a usable registration, the homing's own."""
        st = self.state
        return {
            "key_switches": st.switches,
            "relocalisations": st.relocalisations,
            "steps_with_vision": st.vision_steps,
            "registrations_rejected": st.rejected,
            "phase": self.progress.phase.value,
            **self.homing.summary_state(),
        }


def _pose_telemetry(pose: Pose) -> dict[str, float]:
    """The follower's pose in its telemetry (:data:`~hbvs.route.frame.POSE_FIELDS`)."""
    return dict(zip(POSE_FIELDS, (pose.x, pose.z, math.degrees(pose.phi)), strict=True))


def make_follower(
    route: Route,
    config: SimConfig,
    camera: Camera,
    resolution: Resolution | None,
    progress: RouteProgress,
) -> RouteFollower:
    """The follower of ``route`` (``config``: its ``[route.follow]``, ``[controller]`` and
    ``[robot]``); ``fov_homing`` (``d_hat``: the last key's plane) homes on the last key.
    """
    last, controller = route.keys[-1], config.controller
    d_home = 1.0 / float(np.linalg.norm(last.plane)) if last.plane is not None else 0.5
    homing = controller.fov_homing.model_copy(update={"wall_distance_estimate_m": d_home})
    homing_config = controller.model_copy(update={"name": "fov_homing", "fov_homing": homing})
    inner = make_controller(homing_config, camera, resolution, config.robot.drive().limit)
    alpha = (float(camera.K[0, 0]), float(camera.K[1, 1]))
    return RouteFollower(route, config.route.follow, inner, progress, alpha, d_home)
