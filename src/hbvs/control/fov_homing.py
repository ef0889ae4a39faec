"""A homing controller that uses only the homography and keeps the target in view.

It works on the pose that the planar decomposition of ``K^-1 H K`` gives up to the wall
distance, ``(x/d, z/d, phi)``; the law's estimate ``d_hat`` of the distance only scales speeds
and tolerances into metres. No epipole, no fundamental matrix, no rig.

Phases (a practical version of the path primitives of Bhattacharya, Murrieta-Cid and Hutchinson,
IEEE T-RO 2007, which López-Nicolás et al., IEEE T-SMC-B 2010, follow with homography-based
switching: straight segments, turns in place, and a bounded heading that keeps the target in
the field of view):

- **approach**: drive forward towards a look-ahead point on the target's optical axis,
  ``phi_d = atan2(x, L)`` with ``L = max(L_min, c |z|)``. With ``c < 1`` the lateral error falls
  faster than the distance (``x ~ |z|^(1/c)``), so the heading comes to zero as ``z`` does. The
  speed falls with the distance to go. ``phi_d`` is clamped so that the target's centre (the
  wall point on the target's optical axis) stays at least ``fov_margin_deg`` inside the field of
  view; when the target is already outside that band the robot turns in place first.
- **reverse**: if the robot reaches the target's depth with a lateral error, it backs up
  (steering so that the lateral error shrinks) far enough behind the target to correct ``x``
  within the field of view, and approaches again.
- **settle**: at the target's depth the robot stands still and averages a few pose estimates;
  the stop rule (:mod:`hbvs.control.endgame`) decides from their mean and standard error and
  from the wheels' resolution whether any residual is worth a move: a lateral one is fixed by a
  **shift** (turn, back up, turn back, drive in; beyond ``shift_max_m`` a reverse and a new
  approach), a depth or heading one by a **creep** along the axis; when none is, moving can no
  longer improve the pose and the run is **done**.

``w = k_phi * wrap(phi_d - phi)``, bounded by ``w_max``; ``v`` bounded by ``v_max``. The drive
then scales ``(v, w)`` together to the wheel limit, keeping the curvature. Commands are
continuous within a phase, and the phases switch with hysteresis, so there is no chattering
near the goal.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from pydantic import Field

from hbvs.control.base import Command, Status, WheelLimit
from hbvs.control.endgame import Endgame, EndgameParams, Outcome, Resolution, reverse_distance
from hbvs.control.predict import CommandHistory
from hbvs.control.telemetry import PHASE_CODES, Phase
from hbvs.core.geometry import ScaledPose, target_bearing, wrap_angle
from hbvs.core.measurement import Measurement
from hbvs.core.params import Params


class FovHomingParams(Params):
    """Parameters of the FOV homing controller (SI units in the names)."""

    wall_distance_estimate_m: float = Field(
        0.5, ge=0.01, le=100, description="d_hat: scales the estimated pose into metres"
    )
    v_max_m_s: float = Field(
        0.13,
        gt=0,
        le=10,
        description="largest forward or reverse speed (the wheels may allow less)",
    )
    w_max_rad_s: float = Field(3.0, gt=0, le=100, description="largest turn rate")
    k_v: float = Field(4.0, gt=0, le=1000, description="speed per metre still to go, 1/s")
    k_phi: float = Field(4.0, gt=0, le=1000, description="heading gain, 1/s")
    dead_time_gain: float = Field(
        0.35,
        gt=0,
        le=10,
        description="gains are capped at this / (dead time): stable on a slow loop",
    )
    predict: bool = Field(
        True,
        description="act on the pose predicted for when the command takes effect, from the "
        "commands sent since the image (dead-time compensation)",
    )
    prediction_residual: float = Field(
        0.25,
        ge=0,
        le=1,
        description="share of the latency the prediction is taken not to remove (slip, lag, "
        "jitter): the dead time the gains are capped for",
    )
    lookahead_ratio: float = Field(
        0.3, gt=0, lt=1, description="c in L = c |z|: below 1 the heading vanishes with z"
    )
    lookahead_min_m: float = Field(0.05, gt=0, le=10, description="L never shorter than this")
    fov_margin_deg: float = Field(
        5.0, ge=0, le=85, description="keep the target this far inside it"
    )
    lateral_tol_m: float = Field(
        0.0006,
        gt=0,
        le=1,
        description="|x| within twice which the first approach ends driving straight",
    )
    arrive_m: float = Field(0.002, gt=0, le=1, description="|z| below which an approach ends")
    position_tol_m: float = Field(
        0.005, gt=0, le=10, description="largest distance to the target the stop rule accepts"
    )
    heading_tol_deg: float = Field(
        0.2, gt=0, le=180, description="largest heading error the stop rule accepts"
    )
    endgame: EndgameParams = EndgameParams()


class FovHomingController:
    """The FOV-aware homing controller (see the module docstring).

    Parameters
    ----------
    params : FovHomingParams
        Gains, limits and tolerances.
    hfov : float
        The camera's horizontal field of view, radians.
    resolution : Resolution, optional
        The smallest pose change the robot's wheels can make (none: a continuous drive).
    limit : callable, optional
        The wheels' limit, ``(v, w) -> (v, w)`` (e.g. :meth:`hbvs.robot.diffdrive.DiffDrive.limit`):
        every command is scaled to it here, so that the commands the prediction integrates are
        the ones the wheels carry out (none: the commands are the law's, and the drive may
        scale them).
    """

    name = "fov_homing"
    telemetry_fields = ("phase", "x_hat_m", "z_hat_m", "phi_d_deg", "target_bearing_deg")

    def __init__(
        self,
        params: FovHomingParams,
        hfov: float,
        resolution: Resolution | None = None,
        limit: WheelLimit | None = None,
    ) -> None:
        self.params = params
        self.hfov = hfov
        self.resolution = resolution or Resolution()
        self.limit = limit
        self.history = CommandHistory()
        self.reset()

    def reset(self) -> None:
        """Start over in the approach phase."""
        p = self.params
        self.phase = Phase.APPROACH
        self._started = False
        self._moved = False
        self.reversals = 0
        self._back = 0.0  # how far behind the target a reverse goes: set by each reversal
        self._early = False  # whether the reverse under way began before the target's depth
        self._fine = False
        self._final = Command.stop(Status.CONVERGED, "")
        self._t_prev: float | None = None
        self._periods: deque[float] = deque(maxlen=5)
        self._k_phi, self._k_v = p.k_phi, p.k_v
        self._v_max, self._w_max = p.v_max_m_s, p.w_max_rad_s
        self.pace = 1.0  # 1: full speed; below 1 the whole law runs slower (a slow loop)
        self.history.clear()
        self.endgame = Endgame(
            p.endgame,
            self.resolution,
            (p.position_tol_m, math.radians(p.heading_tol_deg)),
            p.k_phi,
            p.w_max_rad_s,
        )

    @property
    def corrections(self) -> int:
        """Corrective moves made in the endgame so far."""
        return self.endgame.corrections

    def summary_state(self) -> dict[str, Any]:
        """Retries, corrective moves, the phase it ended in and the settled estimate."""
        state: dict[str, Any] = {
            "reversals": self.reversals,
            "corrections": self.corrections,
            "phase": self.phase.value,
        }
        if self.endgame.settled is not None:
            x, z, phi = self.endgame.settled.mean
            state["settled_estimate"] = {"x_m": x, "z_m": z, "phi_deg": math.degrees(phi)}
        return state

    # --- geometry -------------------------------------------------------------------------

    def target_bearing(self, pose: ScaledPose) -> float:
        """Bearing (radians, positive to the right) of the target centre in the current view."""
        return target_bearing(pose)

    def _half_band(self) -> float:
        """Half the field of view less its margin, radians (zero if the margin takes it all)."""
        return max(0.0, self.hfov / 2 - math.radians(self.params.fov_margin_deg))

    def _reach(self) -> float:
        """``tan`` of the widest heading the band allows toward the axis (at least a degree's,
        so that a margin as wide as the view still lets an approach begin).
        """
        return math.tan(max(math.radians(1.0), self._half_band()))

    def _out_of_reach(self, x: float, z: float) -> bool:
        """Whether the approach cannot remove the lateral error ``x`` before the target's depth
        (metres): even a straight line at the widest heading that keeps the target in view
        would end beside it, by more than a shift fixes. Backing up first is then shorter.
        """
        p = self.params
        ahead = abs(min(z, 0.0))
        return abs(x) > max(p.endgame.shift_max_m, ahead * self._reach())

    def _within_reach(self, x: float, z: float) -> bool:
        """Whether an early reverse (see :meth:`_out_of_reach`) has backed up far enough: the
        lateral error is now within four fifths of what the widest heading removes on the way in.
        """
        if not self._early:
            return False
        reach = 0.8 * abs(min(z, 0.0)) * self._reach()
        return abs(x) <= reach and -z >= self.params.endgame.back_min_m

    def heading_band(self, pose: ScaledPose) -> tuple[float, float]:
        """Headings (radians) that keep the target centre inside the field of view's margin."""
        half = self._half_band()
        # the heading that looks straight at the target centre: bearing 0
        psi_t = pose.phi - self.target_bearing(pose)
        return psi_t - half, psi_t + half

    # --- law ------------------------------------------------------------------------------

    def update(self, measurement: Measurement) -> Command:
        """One step of the controller."""
        command = self._update(measurement)
        if self.limit is not None and (command.v or command.w):
            v, w = self.limit(command.v, command.w)
            command = Command(v, w, command.status, command.message, command.telemetry)
        # the wheels carry it out from when it arrives there
        start = measurement.t + max(0.0, measurement.latency_s)
        self.history.record(start, command.v, command.w)
        return command

    def _update(self, m: Measurement) -> Command:
        if self.phase is Phase.DONE:  # the run has ended: it stays ended
            return self._final
        self._schedule(m)
        if not m.valid or m.pose_scaled is None:
            return Command.stop(Status.HOLD, m.reason or "no pose estimate")
        p = self.params
        d = p.wall_distance_estimate_m
        now = m.pose_scaled.in_metres(d)
        if p.predict:
            now = self.history.predict(now, m.t, m.latency_s)
        x, z, phi = now.x, now.z, now.phi
        pose = ScaledPose(x / d, z / d, phi)
        telemetry = {
            "x_hat_m": x,
            "z_hat_m": z,
            "target_bearing_deg": math.degrees(self.target_bearing(pose)),
        }
        if not self._started:
            self._started = True
            if math.hypot(x, z) <= p.position_tol_m and abs(math.degrees(phi)) <= p.heading_tol_deg:
                self.endgame.start(moving=False)
        if self.phase is Phase.APPROACH and not self.endgame.active and self._out_of_reach(x, z):
            self.phase = Phase.REVERSE  # back up now, not after driving to the target's depth
            self.reversals += 1
            self._back = max(reverse_distance(x, p.endgame), 2.0 * abs(x) / self._reach())
            self._early = True
        elif self.phase is Phase.APPROACH and z > -p.arrive_m:
            self.endgame.start(moving=self._moved)
        elif self.phase is Phase.REVERSE and (z <= -self._back or self._within_reach(x, z)):
            self.phase = Phase.APPROACH
        if self.endgame.active:
            done = self._endgame(m.t, x, z, phi, telemetry)
            if done is not None:
                return done
        phi_d, v, rate = self._drive(pose, x, z, phi)
        err = float(wrap_angle(phi_d - phi))
        if phi_d == 0.0 and abs(err) <= math.radians(p.heading_tol_deg) / 2 and not self._fine:
            err = 0.0  # dead band: no dithering on heading noise once aligned
        w = max(-self._w_max, min(self._w_max, rate + self._k_phi * err))
        return self._command(v, w, phi_d, telemetry)

    def _schedule(self, m: Measurement) -> None:
        """Slow the whole law down for the loop's dead time.

        The dead time is the measurement's latency plus half the period seen between
        measurements; a sampled loop with dead time ``tau`` stays well damped while
        ``k tau`` is about a third or less (``dead_time_gain``). Every gain and speed limit is
        scaled by one factor, so the paths keep their shape and only take longer.
        """
        p = self.params
        if self._t_prev is not None and m.t > self._t_prev:
            self._periods.append(m.t - self._t_prev)
        self._t_prev = m.t
        period = sorted(self._periods)[len(self._periods) // 2] if self._periods else 0.0
        latency = max(0.0, m.latency_s)
        dead = (p.prediction_residual * latency if p.predict else latency) + 0.5 * period
        fastest = max(p.k_phi, p.k_v, p.endgame.creep_gain)
        self.pace = min(1.0, p.dead_time_gain / (dead * fastest)) if dead > 0 else 1.0
        self._k_phi, self._k_v = self.pace * p.k_phi, self.pace * p.k_v
        self._v_max, self._w_max = self.pace * p.v_max_m_s, self.pace * p.w_max_rad_s
        self.endgame.schedule(self.pace, period, m.latency_s)

    def _command(self, v: float, w: float, phi_d: float, telemetry: dict[str, float]) -> Command:
        self._moved = self._moved or v != 0.0 or w != 0.0
        telemetry["phi_d_deg"] = math.degrees(phi_d)
        telemetry["phase"] = PHASE_CODES.code(self.phase)
        return Command(v, w, Status.RUNNING, "", telemetry)

    def _endgame(
        self, t: float, x: float, z: float, phi: float, telemetry: dict[str, float]
    ) -> Command | None:
        """The endgame's command, or ``None`` when it hands the robot back to the approach."""
        step = self.endgame.step(t, x, z, phi)
        if step.outcome is Outcome.DONE:
            self.phase = Phase.DONE
            telemetry["phase"] = PHASE_CODES.code(Phase.DONE)
            where = self.endgame.describe()
            n = self.corrections
            if not self._moved and step.clean:
                status, message = Status.AT_TARGET, f"already at the target: {where}"
            elif step.clean:
                status = Status.CONVERGED
                message = f"at {self.endgame.limit} after {n} correction(s): {where}"
            elif step.reached:
                status, message = Status.CONVERGED, f"stopped after {n} corrections: {where}"
            else:
                status = Status.FAILED
                message = f"could not reach the target in {n} corrections: {where}"
            self._final = Command.stop(status, message, **telemetry)
            return self._final
        self._fine = True
        if step.outcome is Outcome.REVERSE:
            self.phase = Phase.REVERSE
            self.reversals += 1
            self._back = max(step.back_m, self.params.arrive_m * 4)
            self._early = False
            return None
        if step.outcome is Outcome.APPROACH:
            self.phase = Phase.APPROACH
            return None
        self.phase = Phase(step.move.value)
        return self._command(step.v, step.w, math.nan, telemetry)

    def _drive(
        self, pose: ScaledPose, x: float, z: float, phi: float
    ) -> tuple[float, float, float]:
        """Desired heading (radians), speed (m/s) and the rate at which that heading changes
        as the robot drives at that speed (rad/s: the turn's feed-forward) of the approach or
        the reverse.
        """
        p = self.params
        lmin = p.endgame.fine_lookahead_min_m if self._fine else p.lookahead_min_m
        lateral_ok = self.endgame.tolerances()[0] if self._fine else p.lateral_tol_m
        if self.phase is Phase.REVERSE:
            back = self._back
            reach = max(abs(z), back)
            look = max(lmin, p.lookahead_ratio * reach)
            phi_d = -math.atan2(x, look)
            # back to z = -back: from behind the target (z < 0) or from past it (z > 0)
            v = -min(self._v_max, self._k_v * (back + z) + 0.2 * self._v_max)
            grows = p.lookahead_ratio * reach > lmin and abs(z) > back
            sign = -1.0
        else:
            look = max(lmin, p.lookahead_ratio * abs(z))
            # on the axis (within the tolerance) the last stretch is driven straight: steering on
            # noise would only dither
            on_axis = abs(x) <= lateral_ok / 2 and abs(z) < lmin
            phi_d = 0.0 if on_axis else math.atan2(x, look)
            v = min(self._v_max, self._k_v * max(0.0, -z))
            grows, sign = p.lookahead_ratio * abs(z) > lmin, 1.0
        lo, hi = self.heading_band(pose)
        clamped = not lo <= phi_d <= hi
        phi_d = min(max(phi_d, lo), hi)
        # target well outside the band: turn towards it before driving on
        slack = math.radians(p.fov_margin_deg) / 2
        if not lo - slack <= phi <= hi + slack:
            v = 0.0
        rate = 0.0
        if phi_d != 0.0 and not clamped:
            # d/dt atan2(x, L) with xdot = -sin(phi) v and, while L = c |z| (z < 0 ahead, the
            # reverse's |z| > back behind), Ldot = -c cos(phi) v
            x_dot = -math.sin(phi) * v
            look_dot = -p.lookahead_ratio * math.cos(phi) * v if grows else 0.0
            rate = sign * (look * x_dot - x * look_dot) / (x * x + look * look)
        return phi_d, v, rate
