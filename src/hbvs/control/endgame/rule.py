"""The stop rule at the noise limit: settle, average, and decide from the estimate's spread.

See :mod:`hbvs.control.endgame` for the idea. This module holds the endgame's parameters, the
wheels' resolution, the settled estimate (mean and standard error of a window of pose
estimates) and the verdict drawn from it: done, or which residual to correct first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from pydantic import Field

from hbvs.core.params import Params


class EndgameParams(Params):
    """How the FOV homing controller ends a run (stand still, average, decide, correct).

    The settle (``settle_frames``, ``settle_skip``) and the decision (``confidence``, the
    floors) are the stop rule of this module; the rest shape the corrections of
    :mod:`hbvs.control.endgame.moves`: ``shift_*`` the shift of a small lateral error,
    ``back_*`` the reverse of a larger one, ``creep_max_m`` the depth error beyond which a new
    approach starts instead of a creep, ``speed_m_s`` and ``creep_gain`` the timed drives
    (speed ``min(speed_m_s, creep_gain * distance)``, m/s), ``turn_gain`` the timed turns,
    ``max_corrections`` their budget.
    """

    settle_frames: int = Field(6, ge=3, le=200, description="pose estimates averaged at rest")
    settle_skip: int = Field(
        0,
        ge=0,
        le=20,
        description="frames ignored after stopping beyond those older than a period (with the "
        "controller's prediction off: at least the command delay)",
    )
    confidence: float = Field(
        3.0, gt=0, le=10, description="standard errors a residual must exceed to be corrected"
    )
    position_floor_m: float = Field(
        2e-4, ge=0, le=0.01, description="never correct a position residual below this"
    )
    heading_floor_deg: float = Field(
        0.02, ge=0, le=1, description="never correct a heading residual below this"
    )
    max_corrections: int = Field(
        12, ge=0, le=100, description="corrective moves before the run stops where it is"
    )
    creep_gain: float = Field(
        4.0,
        gt=0,
        le=10,
        description="speed of a corrective drive per metre it has to go, 1/s, up to speed_m_s "
        "(a short drive lasts 1 / this); also slows a slow loop's pace",
    )
    turn_gain: float = Field(
        5.0,
        gt=0,
        le=20,
        description="turn rate of a corrective turn per radian it has to go, 1/s, up to the "
        "controller's w_max (a short turn lasts 1 / this)",
    )
    creep_max_m: float = Field(
        0.01, gt=0, le=1, description="settled depth error beyond which a new approach starts"
    )
    shift_max_m: float = Field(
        0.01, gt=0, le=1, description="largest lateral error fixed by a short shift manoeuvre"
    )
    shift_min_m: float = Field(0.015, gt=0, le=1, description="shortest back-up of a shift")
    shift_max_back_m: float = Field(0.05, gt=0, le=1, description="longest back-up of a shift")
    shift_per_lateral: float = Field(
        20.0, gt=0, le=1000, description="back-up of a shift per metre of lateral error"
    )
    speed_m_s: float = Field(0.05, gt=0, le=1, description="top speed of corrective moves")
    back_min_m: float = Field(
        0.06,
        gt=0,
        le=1,
        description="shortest reverse when the lateral error is too large to shift",
    )
    back_per_lateral: float = Field(
        30.0, gt=0, le=1000, description="reverse distance per metre of such a lateral error"
    )
    back_max_m: float = Field(
        0.1,
        gt=0,
        le=1,
        description="longest such reverse, m, unless the error needs more (three times it)",
    )
    fine_lookahead_min_m: float = Field(
        0.03, gt=0, le=1, description="look-ahead floor of the approaches after the first"
    )


@dataclass(frozen=True)
class Resolution:
    """The smallest change of pose the robot can make (its wheels move in whole steps).

    Attributes
    ----------
    position_m : float
        One wheel step of travel, metres.
    heading_rad : float
        One wheel step over the axle, radians.
    """

    position_m: float = 0.0
    heading_rad: float = 0.0

    @classmethod
    def of_wheels(cls, metres_per_step: float, axle_m: float) -> Resolution:
        """The resolution of a differential drive whose wheels move in whole steps."""
        return cls(position_m=metres_per_step, heading_rad=metres_per_step / axle_m)


class Verdict(StrEnum):
    """What the settled estimate says to do."""

    DONE = "done"
    LATERAL = "lateral"
    CREEP = "creep"


@dataclass(frozen=True)
class Settled:
    """Pose estimates averaged while standing still.

    Attributes
    ----------
    mean : tuple of float
        Mean ``(x, z, phi)``: metres (scaled by ``d_hat``), metres, radians.
    stderr : tuple of float
        Standard error of each mean, same units.
    frames : int
        Number of estimates averaged (wild ones left out).
    """

    mean: tuple[float, float, float]
    stderr: tuple[float, float, float]
    frames: int

    @classmethod
    def of(cls, poses: list[tuple[float, float, float]]) -> Settled:
        """Mean and standard error of ``(x, z, phi)`` estimates, wild ones left out.

        An estimate more than four robust standard deviations (1.4826 times the median
        absolute deviation) from the median in any coordinate is left out; the rest give the
        mean and its standard error. With fewer than three left, the median and the robust
        spread are used.
        """
        a = np.asarray(poses, dtype=float)
        median = np.median(a, axis=0)
        sigma = 1.4826 * np.median(np.abs(a - median), axis=0)
        keep = np.all(np.abs(a - median) <= 4.0 * sigma + 1e-15, axis=1)
        if keep.sum() >= 3:
            kept = a[keep]
            se = kept.std(axis=0, ddof=1) / math.sqrt(len(kept))
            return cls(tuple(kept.mean(axis=0)), tuple(se), int(keep.sum()))  # type: ignore[arg-type]
        se = 1.2533 * sigma / math.sqrt(len(a))
        return cls(tuple(median), tuple(se), len(a))  # type: ignore[arg-type]


def on_loop(resolution: Resolution, period_s: float) -> Resolution:
    """The smallest pose change one corrective move can make on a loop of this period.

    A command holds for a whole period and the wheels' slowest rate is a step a second (a
    drive: both wheels; a turn in place: both, opposite ways, twice ``heading_rad``), so on a
    loop slower than that the shortest move is longer than the wheels' own step: at 1.4 Hz a
    turn in place covers 0.7 steps of both wheels, 1.4 steps over the axle.

    Parameters
    ----------
    resolution : Resolution
        The wheels' own step.
    period_s : float
        The loop's period, seconds (0: not known yet).
    """
    return Resolution(
        position_m=resolution.position_m * max(1.0, period_s),
        heading_rad=max(resolution.heading_rad, 2.0 * resolution.heading_rad * period_s),
    )


def floors(params: EndgameParams, resolution: Resolution) -> tuple[float, float]:
    """Residuals never worth a move, whatever the noise: ``(position m, heading rad)``.

    One step of the wheels fixes a residual only if it exceeds half a step.
    """
    return (
        max(params.position_floor_m, 0.5 * resolution.position_m),
        max(math.radians(params.heading_floor_deg), 0.5 * resolution.heading_rad),
    )


def tolerances(
    settled: Settled, params: EndgameParams, resolution: Resolution
) -> tuple[float, float, float]:
    """Residuals below these are noise or below the wheels' resolution: ``(x, z, phi)``."""
    k = params.confidence
    se_x, se_z, se_phi = settled.stderr
    floor_pos, floor_phi = floors(params, resolution)
    return max(k * se_x, floor_pos), max(k * se_z, floor_pos), max(k * se_phi, floor_phi)


def verdict(settled: Settled, params: EndgameParams, resolution: Resolution) -> Verdict:
    """Done when no residual is real and resolvable; else the correction to make first.

    A lateral residual comes first: its fix (reverse and approach again) also redoes depth and
    heading.
    """
    tol_x, tol_z, tol_phi = tolerances(settled, params, resolution)
    x, z, phi = settled.mean
    if abs(x) > tol_x:
        return Verdict.LATERAL
    if abs(z) > tol_z or abs(phi) > tol_phi:
        return Verdict.CREEP
    return Verdict.DONE
