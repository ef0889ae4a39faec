"""The smooth polar-coordinate law of Aicardi, Casalino, Bicchi and Balestrino (IEEE RAM 1995).

A classic to measure ``fov_homing`` against: time-invariant, smooth, and globally convergent for
the unicycle, on the pose hbvs estimates from the homography (the planar decomposition gives
``(x/d, z/d, phi)``; the law's ``d_hat`` scales it into metres: this is the class of Zhang, Fang
and Liu, IEEE T-RO 2011). It knows nothing of the field of view.

In the goal's planar frame (``X`` along the target's optical axis, ``Y`` to its left: ``X = z``,
``Y = -x``, heading ``phi``), with ``e`` the distance to the goal, ``theta`` the direction of the
vector from the robot to the goal and ``alpha = theta - phi``:

    e_dot = -u cos(alpha),  alpha_dot = -w + u sin(alpha) / e,  theta_dot = u sin(alpha) / e

and the law (their (13)-(14))

    u = gamma cos(alpha) e,
    w = k alpha + gamma cos(alpha) sin(alpha) / alpha * (alpha + h theta)

makes ``V = (lambda e^2 + alpha^2 + h theta^2) / 2`` fall as
``V_dot = -lambda gamma cos(alpha)^2 e^2 - k alpha^2`` (``docs/controllers.md`` derives it; a test
checks it). Our choices: the gains; the saturation, which scales ``u`` and ``w`` by one factor
(to ``v_max_m_s``, ``w_max_rad_s`` and the wheel limit), so that ``V_dot`` keeps its sign (every
term of it scales by the same factor) and the path its curvature; the prediction of the pose
over the loop's dead time (as ``fov_homing``'s); and the end, which the paper does not have:
within ``position_tol_m`` of the goal the direction ``theta`` is the estimate's noise, so the law
stops translating and turns in place to zero heading (``w = -k phi``), and the run ends once the
estimate has been within both tolerances for ``hold_frames`` frames in a row.
"""

from __future__ import annotations

import math

from pydantic import Field

from hbvs.control.base import Command, Status, WheelLimit
from hbvs.control.hold import HeldLaw, HeldLawParams
from hbvs.core.geometry import Pose, wrap_angle


class PolarParams(HeldLawParams):
    """Gains and limits of the polar law (``[controller.polar]``)."""

    gamma: float = Field(2.0, gt=0, le=100, description="speed gain, 1/s (u = gamma cos a e)")
    k: float = Field(4.0, gt=0, le=100, description="gain on alpha, 1/s")
    h: float = Field(1.0, gt=0, le=100, description="weight of theta against alpha")
    v_max_m_s: float = Field(0.13, gt=0, le=10, description="largest speed")
    w_max_rad_s: float = Field(3.0, gt=0, le=100, description="largest turn rate")


def polar_state(x: float, z: float, phi: float) -> tuple[float, float, float]:
    """``(e, alpha, theta)`` of a pose in the target frame (metres, radians).

    ``e`` is the distance to the goal, ``theta`` the direction from the robot to the goal in
    the goal's frame (``X = z`` ahead, ``Y = -x`` to the left), ``alpha = theta - phi``, both
    wrapped to ``[-pi, pi)``. At the goal (``e = 0``) ``theta`` is taken as zero.
    """
    e = math.hypot(x, z)
    theta = math.atan2(x, -z) if e > 0.0 else 0.0  # the vector (-X, -Y) = (-z, x)
    return e, float(wrap_angle(theta - phi)), float(wrap_angle(theta))


def polar_law(
    e: float, alpha: float, theta: float, gamma: float, k: float, h: float
) -> tuple[float, float]:
    """Aicardi et al.'s ``(u, w)`` (m/s, rad/s) for the state ``(e, alpha, theta)``."""
    u = gamma * math.cos(alpha) * e
    sinc = math.sin(alpha) / alpha if abs(alpha) > 1e-9 else 1.0
    w = k * alpha + gamma * math.cos(alpha) * sinc * (alpha + h * theta)
    return u, w


def lyapunov_rate(
    e: float, alpha: float, theta: float, u: float, w: float, lam: float, h: float
) -> float:
    """``dV/dt`` of ``V = (lam e^2 + alpha^2 + h theta^2) / 2`` under ``(u, w)`` (for the tests
    and the derivation: with the law, it is ``-lam gamma cos(alpha)^2 e^2 - k alpha^2``).
    """
    e_dot = -u * math.cos(alpha)
    spin = u * math.sin(alpha) / e if e > 0 else 0.0
    return lam * e * e_dot + alpha * (-w + spin) + h * theta * spin


class PolarController(HeldLaw):
    """The polar law on the estimated pose (see the module docstring).

    Parameters
    ----------
    params : PolarParams
        Gains, limits and the stop rule.
    limit : callable, optional
        The wheels' limit ``(v, w) -> (v, w)``; commands are scaled to it here, so that the
        prediction integrates what the wheels do.
    """

    name = "polar"
    telemetry_fields = ("e_m", "alpha_deg", "theta_deg")

    def __init__(self, params: PolarParams, limit: WheelLimit | None = None) -> None:
        super().__init__(params, limit)
        self.params: PolarParams = params
        self.reset()

    def law(self, pose: Pose) -> Command:
        """Aicardi et al.'s law, saturated by one common factor, or the turn at the goal."""
        p = self.params
        e, alpha, theta = polar_state(pose.x, pose.z, pose.phi)
        telemetry = {
            "e_m": e,
            "alpha_deg": math.degrees(alpha),
            "theta_deg": math.degrees(theta),
        }
        if (done := self.hold.update(pose, **telemetry)) is not None:
            return done
        if self.hold.near(pose):  # theta is noise here: turn in place to zero heading
            u, w = 0.0, -p.k * pose.phi
        else:
            u, w = polar_law(e, alpha, theta, p.gamma, p.k, p.h)
        scale = min(1.0, p.v_max_m_s / max(abs(u), 1e-12), p.w_max_rad_s / max(abs(w), 1e-12))
        v, w = scale * u, scale * w
        if self.limit is not None:
            v, w = self.limit(v, w)
        return Command(v, w, Status.RUNNING, "", telemetry)
