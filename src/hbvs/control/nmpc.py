"""A nonlinear model-predictive controller on the predicted homography (optional: CasADi).

Installed with ``pip install "hbvs[nmpc]"``. Over a horizon of ``horizon_steps`` control periods
(about half a second) it chooses the commands ``(v_k, w_k)`` that bring the homography predicted
by the unicycle model closest to the identity (the target's view), under the wheel limits as
bounds and with the target's centre kept inside the field of view as a constraint. The first
command is sent; the next step solves again from the new estimate (receding horizon), warm
started from the last solution.

The homography is the calibrated one of :func:`hbvs.core.geometry.homography_from_pose`,
``E = R(phi) (I - p n^T / d)`` for the wall facing the target (``n = (0, 0, 1)``): for planar
motion only four entries move, ``E11 = cos phi``, ``E13 = -cos phi x/d + sin phi (1 - z/d)``,
``E31 = -sin phi``, ``E33 = sin phi x/d + cos phi (1 - z/d)`` (:func:`planar_entries`; a test
checks them against the numerical homography). The stage cost is
``q_pos (E13^2 + (E33 - 1)^2) + q_rot (E31^2 + (E11 - 1)^2) + r (v^2 + w^2)``, the terminal cost
``terminal_weight`` times the stage's pose terms. The field of view: the target's centre (the
wall point ``(0, d)``) at bearing ``b`` with ``|tan b| <= tan(hfov/2 - margin)``, written without
the division (linear in the direction's components) and softened by a slack with a large weight,
so that a start at the band's edge stays feasible.

Our choices: the weights, the horizon, the slack, a stop rule as the polar law's (within
``position_tol_m`` and ``heading_tol_deg`` for ``hold_frames`` frames; a short horizon on a
nonholonomic robot may come to rest beside the goal, and then the run ends on its time limit);
the pose is predicted over the dead time as the other laws do.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import Field

from hbvs.control.base import Command, Status, WheelLimit
from hbvs.control.hold import HeldLaw, HeldLawParams
from hbvs.core.errors import ConfigError
from hbvs.core.geometry import Pose


class NmpcParams(HeldLawParams):
    """Horizon, weights and limits of the model-predictive controller (``[controller.nmpc]``)."""

    horizon_steps: int = Field(5, ge=2, le=50, description="control periods predicted")
    step_s: float = Field(0.1, gt=0, le=2, description="model step, s (one control period)")
    q_pos: float = Field(10.0, gt=0, le=1e6, description="weight of E13 and E33 - 1")
    q_rot: float = Field(10.0, gt=0, le=1e6, description="weight of E31 and E11 - 1")
    r: float = Field(0.01, ge=0, le=1e6, description="weight of v^2 + w^2")
    terminal_weight: float = Field(20.0, ge=0, le=1e6, description="terminal pose cost / stage")
    fov_margin_deg: float = Field(5.0, ge=0, le=85, description="keep the centre this far inside")
    slack_weight: float = Field(1e4, gt=0, le=1e9, description="cost of leaving the band")
    axle_m: float = Field(
        0.053, gt=0, le=5, description="wheel base of the bounds, without a wheel limit given"
    )
    wheel_speed_m_s: float = Field(
        0.1288, gt=0, le=10, description="largest wheel speed, without a wheel limit given"
    )
    max_iterations: int = Field(60, ge=5, le=1000, description="solver iterations per step")
    lyapunov_weight: float = Field(
        10.0, ge=0, le=1e6, description="weight of the polar law's V in the terminal cost"
    )
    end_gain: float = Field(2.0, gt=0, le=100, description="turn gain within position_tol_m, 1/s")
    end_turn_rad_s: float = Field(0.5, gt=0, le=10, description="turn rate limit there")


def planar_entries(x: Any, z: Any, phi: Any, d: float, cos: Any, sin: Any) -> tuple[Any, ...]:
    """``(E11, E13, E31, E33)`` of the calibrated homography of a planar pose (metres, radians)
    for the wall at ``d`` facing the target; ``cos``/``sin`` are numpy's, math's or CasADi's.
    """
    c, s = cos(phi), sin(phi)
    return c, -c * x / d + s * (1.0 - z / d), -s, s * x / d + c * (1.0 - z / d)


def view_margins(
    x: Any, z: Any, phi: Any, d: float, tan_band: float, cos: Any, sin: Any
) -> tuple[Any, Any]:
    """How far the target's centre is inside the band on either side: both are at least zero
    exactly when its bearing is within ``atan(tan_band)`` (and it is in front of the camera).

    The centre, the wall point ``(0, d)``, lies at ``a`` to the side and ``b`` ahead in the
    camera's axes (its bearing ``atan2(a, b)``, :func:`hbvs.core.geometry.target_bearing`);
    ``|a| <= tan_band b`` is that condition without a division, smooth for the solver.
    """
    dx, dz = -x, d - z
    a = cos(phi) * dx + sin(phi) * dz
    b = -sin(phi) * dx + cos(phi) * dz
    return tan_band * b - a, tan_band * b + a


class NmpcController(HeldLaw):
    """The model-predictive law (see the module docstring).

    Parameters
    ----------
    params : NmpcParams
        Horizon, weights, limits and the stop rule.
    hfov : float
        The camera's horizontal field of view, radians.
    limit : callable, optional
        The wheels' limit, applied to the first command as to every other controller's.

    Raises
    ------
    ConfigError
        CasADi is not installed.
    """

    name = "nmpc"
    telemetry_fields = ("cost", "solver_ms", "solved")

    def __init__(self, params: NmpcParams, hfov: float, limit: WheelLimit | None = None) -> None:
        try:
            import casadi
        except ImportError as exc:  # an optional extra
            raise ConfigError('the nmpc controller needs CasADi: pip install "hbvs[nmpc]"') from exc
        super().__init__(params, limit)
        self.params: NmpcParams = params
        self.hfov = hfov
        self._ca = casadi
        self._wheel, self._axle = params.wheel_speed_m_s, params.axle_m
        if limit is not None:  # the wheels' own: the fastest straight drive and turn in place
            self._wheel = limit(1e3, 0.0)[0]
            self._axle = 2.0 * self._wheel / limit(0.0, 1e3)[1]
        self._solver, self._bounds = self._build()
        self.reset()

    def _build(self) -> tuple[Any, dict[str, list[float]]]:
        """The NLP, built once: decision ``[v_0, w_0, ..., v_N-1, w_N-1, slack_0..N]``."""
        ca, p = self._ca, self.params
        n, dt, d = p.horizon_steps, p.step_s, p.wall_distance_estimate_m
        u = ca.SX.sym("u", 2 * n)
        slack = ca.SX.sym("slack", n + 1)
        start = ca.SX.sym("start", 3)
        x, z, phi = start[0], start[1], start[2]
        tan_band = math.tan(max(math.radians(1.0), self.hfov / 2 - math.radians(p.fov_margin_deg)))
        cost, g = 0.0, []

        def pose_cost(x: Any, z: Any, phi: Any) -> Any:
            e11, e13, e31, e33 = planar_entries(x, z, phi, d, ca.cos, ca.sin)
            return p.q_pos * (e13**2 + (e33 - 1.0) ** 2) + p.q_rot * (e31**2 + (e11 - 1.0) ** 2)

        def in_view(k: int, x: Any, z: Any, phi: Any) -> list[Any]:
            left, right = view_margins(x, z, phi, d, tan_band, ca.cos, ca.sin)
            return [left + slack[k], right + slack[k]]

        g += in_view(0, x, z, phi)
        for k in range(n):
            v, w = u[2 * k], u[2 * k + 1]
            mid = phi + 0.5 * w * dt
            x, z, phi = x - ca.sin(mid) * v * dt, z + ca.cos(mid) * v * dt, phi + w * dt
            cost += pose_cost(x, z, phi) + p.r * (v**2 + w**2)
            g += in_view(k + 1, x, z, phi)
            half = 0.5 * self._axle * w  # the wheel limits, linear in (v, w)
            g += [self._wheel - (v + half), self._wheel + (v + half)]
            g += [self._wheel - (v - half), self._wheel + (v - half)]
        # the terminal cost also holds the polar law's Lyapunov function (lambda = h = 1): a
        # horizon of half a second alone comes to rest beside the goal, where turning toward
        # the axis would first raise the homography cost
        e = ca.sqrt(x * x + z * z + 1e-10)
        theta = ca.atan2(x, -z)
        alpha = ca.atan2(ca.sin(theta - phi), ca.cos(theta - phi))
        lyap = e * e + alpha * alpha + theta * theta
        cost += p.terminal_weight * (pose_cost(x, z, phi) + p.lyapunov_weight * lyap)
        cost += p.slack_weight * ca.sumsqr(slack)
        nlp = {"x": ca.vertcat(u, slack), "p": start, "f": cost, "g": ca.vertcat(*g)}
        options = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.max_iter": p.max_iterations,
            "ipopt.tol": 1e-8,
            "ipopt.warm_start_init_point": "yes",
        }
        solver = ca.nlpsol("hbvs_nmpc", "ipopt", nlp, options)
        w_top = 2.0 * self._wheel / self._axle
        lbx = [-self._wheel, -w_top] * n + [0.0] * (n + 1)
        ubx = [self._wheel, w_top] * n + [math.inf] * (n + 1)
        bounds = {"lbx": lbx, "ubx": ubx, "lbg": [0.0] * int(nlp["g"].shape[0])}
        return solver, bounds

    def reset(self) -> None:
        """Forget the run (and the warm start)."""
        super().reset()
        self._guess = [0.0] * (3 * self.params.horizon_steps + 1)

    def law(self, pose: Pose) -> Command:
        """The first command of the plan from ``pose`` (metres), or the turn at the goal."""
        import time

        p = self.params
        if (done := self.hold.update(pose)) is not None:
            return done
        if self.hold.near(pose):  # theta is noise here
            w = max(-p.end_turn_rad_s, min(p.end_turn_rad_s, -p.end_gain * pose.phi))
            v, w = self.limit(0.0, w) if self.limit is not None else (0.0, w)
            idle = {"cost": math.nan, "solver_ms": 0.0, "solved": math.nan}
            return Command(v, w, Status.RUNNING, "", idle)
        started = time.perf_counter()
        result = self._solver(x0=self._guess, p=[pose.x, pose.z, pose.phi], **self._bounds)
        stats = self._solver.stats()
        solution = [float(value) for value in result["x"].full().ravel()]
        n = p.horizon_steps
        # warm start: the plan shifted by one period, its last command repeated
        self._guess = solution[2 : 2 * n] + solution[2 * n - 2 : 2 * n] + solution[2 * n :]
        v, w = solution[0], solution[1]
        if not (math.isfinite(v) and math.isfinite(w)):
            v, w = 0.0, 0.0
        if self.limit is not None:
            v, w = self.limit(v, w)
        telemetry = {
            "cost": float(result["f"]),
            "solver_ms": 1000.0 * (time.perf_counter() - started),
            "solved": 1.0 if stats.get("success") else 0.0,
        }
        return Command(v, w, Status.RUNNING, "", telemetry)
