"""The seed report's controller, implemented faithfully.

Outputs ``y = (h13, h33)`` of the centred, ``h22``-scaled homography; input-output linearising
law (4.7) with gains ``k13``, ``k33``; reference trajectories chosen by the sign of
``e_CX e_TX`` at the start (case 1: ``<= 0``, case 2: ``> 0``); stop when the outputs stay near
``(0, 1)`` for a few steps; spikes of ``H`` replaced by the last accepted one.

Reference trajectories (``t`` from the first measurement):

- ``h33_ref = (h33(0) + 1)/2 + (h33(0) - 1)/2 cos(pi t / T2)`` for ``t <= T2``, then 1.
- Case 1: ``h13_ref = h13(0) psi(t) / psi(0)`` for ``t <= T2``, then 0.
- Case 2: a cosine from ``h13(0)`` to ``-2/3 h13(0)`` over ``[0, T1]``, then
  ``h13(T1) psi(t) / psi(T1)`` until ``T2``, then 0. ``h13(T1)`` is the measured value at the
  first step past ``T1``, as the report writes it.

The psi-based references need ``d psi / dt``. By default (``psi_rate = "model"``) it is the exact
derivative of ``psi = -atan(x / z)`` along the motion model (4.3),
``dpsi/dt = v (z sin(phi) + x cos(phi)) / (x^2 + z^2)``, evaluated at the measured scaled pose.
It is linear in ``v``, which the law itself sets, so the law and the reference derivative are
solved together in closed form: no finite differences, no extra lag, no amplified noise. The
alternative ``psi_rate = "difference"`` is the backward difference of the measured ``psi``.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import Field, model_validator

from hbvs.control.base import Command, Status
from hbvs.control.filters import SpikeFilter, StopRule
from hbvs.core.geometry import ScaledPose
from hbvs.core.measurement import Measurement
from hbvs.core.params import Params

#: Fraction of ``h13(0)`` that case 2 aims at by ``T1`` (the report's ``-2/3``).
CASE2_INTERMEDIATE = -2.0 / 3.0
#: Below this ``|psi(0)|`` (radians) a case-1 reference is the cosine of ``h33`` applied to h13.
PSI_MIN = 1e-9


class SeedParams(Params):
    """Parameters of the seed controller (units in the names; times in seconds).

    ``T1``, ``T2`` and the thresholds are not given in the report; the defaults are ours:
    ``T2 = 30 s`` keeps the e-puck far below its wheel limit from the report's starts
    (peak about 0.02 m/s), ``T1 = T2 / 3`` leaves two thirds of the time for the psi-based
    approach in case 2. The stop tolerances (0.5 px, 0.001) correspond to about 0.05 deg of
    heading or 0.5 mm of position for a 554 px focal length and a wall 0.5 m away.
    """

    k13: float = Field(4.0, gt=0, le=1000, description="gain on the h13 error, 1/s")
    k33: float = Field(2.0, gt=0, le=1000, description="gain on the h33 error, 1/s")
    t1_s: float = Field(10.0, gt=0, le=36000, description="end of case 2's first segment, s")
    t2_s: float = Field(
        30.0, gt=0, le=36000, description="time at which the references reach (0, 1), s"
    )
    wall_distance_estimate_m: float = Field(
        0.5,
        ge=0.01,
        le=100,
        description="estimate of the wall's distance d ahead of the target (d_pi/n_Z = -d)",
    )
    psi_rate: Literal["model", "difference"] = Field(
        "model", description="dpsi/dt: along the motion model, or a backward difference"
    )
    spike_threshold: float = Field(
        0.15, ge=0, le=100, description="largest accepted jump of K^-1 H K per step; 0 disables"
    )
    spike_max_consecutive: int = Field(
        3, ge=1, le=1000, description="rejections in a row before accepting"
    )
    stop_h13_px: float = Field(0.5, gt=0, le=1000, description="stop rule: tolerance on h13")
    stop_h33: float = Field(1e-3, gt=0, le=1, description="stop rule: tolerance on h33 - 1")
    stop_consecutive: int = Field(
        3, ge=1, le=1000, description="stop rule: steps in a row within both"
    )
    psi_guard_distance: float = Field(
        0.06,
        ge=0,
        le=10,
        description="below this |p|/d psi is not trusted: h13_ref glides to 0 (0: the report)",
    )

    @model_validator(mode="after")
    def _times_ordered(self) -> SeedParams:
        if not self.t1_s < self.t2_s:
            raise ValueError(f"t1_s ({self.t1_s}) must be smaller than t2_s ({self.t2_s})")
        return self

    @property
    def nz_over_dpi(self) -> float:
        """The law's estimate of the seed's ``n_Z / d_pi``, 1/m (negative)."""
        return -1.0 / self.wall_distance_estimate_m


def select_case(e_cx: float, e_tx: float) -> int:
    """The seed's case: 1 if ``e_CX e_TX <= 0``, else 2."""
    return 1 if e_cx * e_tx <= 0.0 else 2


def cosine_blend(t: float, start: float, end: float, duration: float) -> tuple[float, float]:
    """``(start + end)/2 + (start - end)/2 cos(pi t / T)`` until ``T``, then ``end``; and its rate.

    Returns the value and its time derivative (per second).
    """
    if t >= duration:
        return end, 0.0
    arg = math.pi * t / duration
    half = 0.5 * (start - end)
    return 0.5 * (start + end) + half * math.cos(arg), -half * math.pi / duration * math.sin(arg)


def psi_sensitivity(pose: ScaledPose) -> float:
    """``g`` such that ``dpsi/dt = (v / d) g``: ``(z' sin(phi) + x' cos(phi)) / (x'^2 + z'^2)``.

    ``x'``, ``z'`` are the scaled position ``x/d``, ``z/d``; ``g`` is dimensionless.
    """
    r2 = pose.x_over_d**2 + pose.z_over_d**2
    if r2 == 0.0:
        return math.nan
    s, c = math.sin(pose.phi), math.cos(pose.phi)
    return (pose.z_over_d * s + pose.x_over_d * c) / r2


def seed_law(
    h13: float,
    h33: float,
    h13_ref: float,
    h33_ref: float,
    h13_ref_rate: float,
    h33_ref_rate: float,
    params: SeedParams,
    alpha_x: float,
    psi_gain: float = 0.0,
    psi_sensitivity_value: float = 0.0,
) -> tuple[float, float]:
    """Law (4.7): ``(v, w) = L^-1 (dy_ref + k (y_ref - y))``, with an optional psi feedforward.

    Parameters
    ----------
    h13, h33 : float
        Measured outputs (pixels, dimensionless).
    h13_ref, h33_ref, h13_ref_rate, h33_ref_rate : float
        References and their known time derivatives (per second). ``h13_ref_rate`` excludes the
        part that comes from ``dpsi/dt`` when ``psi_gain`` is non-zero.
    params : SeedParams
        Gains and the wall-distance estimate.
    alpha_x : float
        Horizontal focal length, pixels.
    psi_gain : float
        ``beta`` in ``h13_ref = beta psi`` (pixels per radian) while the reference follows psi.
    psi_sensitivity_value : float
        ``g`` of :func:`psi_sensitivity`; with ``psi_gain`` it adds ``beta dpsi/dt`` to the
        reference rate, with ``dpsi/dt = (v/d) g`` solved together with the law.

    Returns
    -------
    tuple of float
        ``v`` (m/s) and ``w`` (rad/s); ``nan`` where ``L`` is singular.
    """
    kappa = params.nz_over_dpi
    u1 = h13_ref_rate + params.k13 * (h13_ref - h13)
    u2 = h33_ref_rate + params.k33 * (h33_ref - h33)
    # kappa v = u2 + h13 w / ax; dpsi/dt = (v/d) g = -kappa v g (kappa = -1/d).
    bg = psi_gain * psi_sensitivity_value
    den = alpha_x * h33 + bg * h13 / alpha_x
    if den == 0.0 or not math.isfinite(den):
        return math.nan, math.nan
    w = (u1 - bg * u2) / den
    v = (u2 + h13 * w / alpha_x) / kappa
    return v, w


class SeedController:
    """The seed's controller with its state: case, initial outputs, psi anchor, filters.

    Parameters
    ----------
    params : SeedParams
        Gains, times, thresholds, wall-distance estimate.
    alpha_x : float
        Horizontal focal length of the camera, pixels.
    """

    name = "seed"
    telemetry_fields = (
        "case",
        "h13_ref",
        "h33_ref",
        "e_h13",
        "e_h33",
        "psi_rate",
        "spike",
        "psi_guard",
    )

    def __init__(self, params: SeedParams, alpha_x: float) -> None:
        self.params = params
        self.alpha_x = alpha_x
        self.spikes = SpikeFilter(params.spike_threshold, params.spike_max_consecutive, alpha_x)
        self.stop_rule = StopRule(params.stop_h13_px, params.stop_h33, params.stop_consecutive)
        self.reset()

    def reset(self) -> None:
        """Forget the run: the next valid measurement is the new ``t = 0``."""
        self.spikes.reset()
        self.stop_rule.reset()
        self.t0: float | None = None
        self.case: int = 0
        self.h13_0 = self.h33_0 = self.psi_0 = math.nan
        self.anchor: tuple[float, float] | None = None  # (h13, psi) where the psi segment starts
        self._last_psi: tuple[float, float] | None = None  # (t, psi) of the last finite psi
        self.guard: tuple[float, float, float] | None = None  # (t, h13_ref, duration) of the glide
        self._last_h13_ref: float | None = None

    def summary_state(self) -> dict[str, Any]:
        """The trajectory case chosen at the start (``None`` before the first measurement)."""
        return {"case": self.case or None}

    def _start(self, m: Measurement) -> Command | None:
        """Initialise on the first valid measurement; a command if the run ends at once."""
        if self.stop_rule.within(m.h13, m.h33):
            note = "" if m.has_epipoles else "; epipoles undefined"
            return Command.stop(
                Status.AT_TARGET,
                f"already at the target (h13 = {m.h13:.3g} px, h33 = {m.h33:.5g}{note}): "
                "nothing to do",
            )
        if not m.has_epipoles:
            return Command.stop(
                Status.FAILED,
                "the epipoles are undefined at the start "
                f"({m.epipole_reason or 'no translation from the target'}); the seed controller "
                "needs them to choose its trajectory: start from another pose",
            )
        self.t0 = m.t
        self.case = select_case(m.e_cx, m.e_tx)
        self.h13_0, self.h33_0, self.psi_0 = m.h13, m.h33, m.psi
        if self.case == 1:
            self.anchor = (self.h13_0, self.psi_0)
        return None

    def _psi_untrusted(self, m: Measurement, t: float) -> bool:
        """Whether the psi-based reference should give way to the glide to 0 (see params)."""
        guard = self.params.psi_guard_distance
        if guard <= 0 or t >= self.params.t2_s or m.pose_scaled is None:
            return False
        if self.case == 2 and t <= self.params.t1_s:
            return False
        return math.hypot(m.pose_scaled.x_over_d, m.pose_scaled.z_over_d) < guard

    def _psi(self, m: Measurement) -> float:
        """Measured psi, or the last finite one (the rig source reuses it between frames)."""
        if math.isfinite(m.psi):
            return m.psi
        return self._last_psi[1] if self._last_psi is not None else math.nan

    def update(self, measurement: Measurement) -> Command:
        """One step of the seed controller; see the module docstring."""
        if not measurement.valid:
            return Command.stop(Status.HOLD, measurement.reason)
        m, spike = self.spikes(measurement)
        if self.t0 is None and (ended := self._start(m)) is not None:
            return ended
        p = self.params
        t = m.t - self.t0
        if self.stop_rule(m.h13, m.h33):
            return Command.stop(
                Status.CONVERGED,
                f"outputs within ({p.stop_h13_px} px, {p.stop_h33}) of (0, 1) for "
                f"{p.stop_consecutive} steps",
                case=self.case,
            )
        h33_ref, h33_rate = cosine_blend(t, self.h33_0, 1.0, p.t2_s)
        psi = self._psi(m)
        beta = 0.0
        h13_rate = 0.0
        if self.guard is None and self._psi_untrusted(m, t):
            last_ref = self._last_h13_ref if self._last_h13_ref is not None else m.h13
            self.guard = (t, last_ref, max(p.t2_s - t, 1.0))
        if self.guard is not None:
            t_g, h13_g, span = self.guard
            h13_ref, h13_rate = cosine_blend(t - t_g, h13_g, 0.0, span)
        elif t >= p.t2_s:
            h13_ref = 0.0
        elif self.case == 2 and t <= p.t1_s:
            h13_ref, h13_rate = cosine_blend(t, self.h13_0, CASE2_INTERMEDIATE * self.h13_0, p.t1_s)
        else:
            if self.anchor is None:  # case 2, first step past T1
                self.anchor = (m.h13, psi)
            h13_anchor, psi_anchor = self.anchor
            if not math.isfinite(psi):
                return Command.stop(Status.HOLD, "no psi measured yet: waiting for the epipoles")
            if abs(psi_anchor) < PSI_MIN:
                # psi(0) = 0 (start on the target's axis): h13 follows the h33 cosine to 0.
                h13_ref, h13_rate = cosine_blend(t, h13_anchor, 0.0, p.t2_s)
            else:
                beta = h13_anchor / psi_anchor
                h13_ref = beta * psi
        psi_rate = 0.0
        g = 0.0
        if beta != 0.0:
            if p.psi_rate == "model" and m.pose_scaled is not None:
                g = psi_sensitivity(m.pose_scaled)
            elif self._last_psi is not None and m.t > self._last_psi[0]:
                psi_rate = (psi - self._last_psi[1]) / (m.t - self._last_psi[0])
                h13_rate = beta * psi_rate
        if math.isfinite(m.psi):
            self._last_psi = (m.t, m.psi)
        self._last_h13_ref = h13_ref
        v, w = seed_law(
            m.h13, m.h33, h13_ref, h33_ref, h13_rate, h33_rate, p, self.alpha_x, beta, g
        )
        if g:
            psi_rate = -p.nz_over_dpi * v * g  # (v / d) g, for the log
        telemetry = {
            "case": self.case,
            "h13_ref": h13_ref,
            "h33_ref": h33_ref,
            "e_h13": h13_ref - m.h13,
            "e_h33": h33_ref - m.h33,
            "psi_rate": psi_rate,
            "spike": float(spike),
            "psi_guard": float(self.guard is not None),
        }
        if not (math.isfinite(v) and math.isfinite(w)):
            return Command.stop(
                Status.HOLD, "decoupling matrix singular (h33 near 0): holding", **telemetry
            )
        return Command(v, w, Status.RUNNING, "", telemetry)
