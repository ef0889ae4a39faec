"""The end of a homing run: stand still, average, and stop at the noise limit.

A fixed tolerance (say 5 mm and 0.2 deg) stops a robot that could still do better, or never stops
one whose estimate is noisier than the tolerance. The rule here decides from the estimate's own
uncertainty instead. At the target's depth the robot stands still for a few frames; the mean of
their pose estimates and its standard error say where it is and how well that is known. A
residual is worth correcting only when it is both statistically real (larger than
``confidence`` standard errors) and larger than what the wheels can resolve (an e-puck wheel
moves in whole motor steps of 0.13 mm, so a heading changes by at least one step over the axle,
about 0.14 deg, and a step fixes a residual only if it exceeds half a step). When no residual
is, moving can no longer improve the pose, and the run ends.

Corrections are the smallest moves that fix one residual. A unicycle cannot move sideways, so a
small lateral error is fixed by a **shift**: turn in place to ``-atan(x / b)``, back up ``b``
along that heading (which removes ``x``), turn back to zero, drive forward to the target's depth.
It steers on the heading only, which the estimate knows far better than the lateral position
away from the goal (there a small error in the wall's normal turns into millimetres of ``x``).
A large lateral error needs a reverse and a fresh approach. A depth or heading error needs a
**creep** along the axis: a turn in place to zero heading, then a straight drive of whole
control periods (drives are not steered: millimetre pose noise would only make the wheels
dither). Each correction is followed by another settle, and their number is bounded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from pydantic import Field

from hbvs.core.params import Params


class EndgameParams(Params):
    """How the FOV homing controller ends a run (stand still, average, decide)."""

    settle_frames: int = Field(12, ge=3, le=200, description="pose estimates averaged at rest")
    settle_skip: int = Field(
        2, ge=0, le=20, description="frames ignored after stopping (command delay, stopping)"
    )
    confidence: float = Field(
        3.0, gt=0, le=10, description="standard errors a residual must exceed to be corrected"
    )
    position_floor_m: float = Field(
        5e-5, ge=0, le=0.01, description="never correct a position residual below this"
    )
    heading_floor_deg: float = Field(
        0.005, ge=0, le=1, description="never correct a heading residual below this"
    )
    max_corrections: int = Field(
        12, ge=0, le=100, description="corrective moves before the run stops where it is"
    )
    creep_gain: float = Field(1.0, gt=0, le=10, description="creep speed per metre to go, 1/s")
    creep_time_s: float = Field(3.0, gt=0, le=60, description="duration of one creep")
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
    speed_m_s: float = Field(0.015, gt=0, le=1, description="top speed of corrective moves")
    back_min_m: float = Field(
        0.06,
        gt=0,
        le=1,
        description="shortest reverse when the lateral error is too large to shift",
    )
    back_per_lateral: float = Field(
        30.0, gt=0, le=1000, description="reverse distance per metre of such a lateral error"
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


def reverse_distance(lateral_m: float, params: EndgameParams, back_max_m: float) -> float:
    """How far behind the target a lateral fix backs up, metres.

    Proportional to the lateral error (room for the look-ahead to remove it), at least
    ``back_min_m``, at most ``back_max_m`` unless the error itself needs more (three times it).
    """
    prop = min(back_max_m, params.back_per_lateral * abs(lateral_m))
    return max(params.back_min_m, prop, 3.0 * abs(lateral_m))


def shift_plan(lateral_m: float, params: EndgameParams) -> tuple[float, float, float]:
    """A shift that removes ``lateral_m``: its heading (rad), drive length and depth (m).

    Backing up a length ``s`` with heading ``h`` changes ``x`` by ``s sin(h)`` and ``z`` by
    ``-s cos(h)`` (``xdot = -sin(phi) v``, ``zdot = cos(phi) v``, ``v < 0``); with
    ``h = -atan(x / b)`` and ``s = hypot(x, b)`` it ends on the axis, ``b`` behind where it began.
    """
    b = max(params.shift_min_m, params.shift_per_lateral * abs(lateral_m))
    b = min(params.shift_max_back_m, b)
    return -math.atan2(lateral_m, b), math.hypot(lateral_m, b), b
