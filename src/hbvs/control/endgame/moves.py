"""The endgame's corrective moves: shifts, reverses and creeps, and how a timed drive is paced.

A correction is a short plan of segments: turns in place to a heading, and straight drives of a
length along it. Both are timed (dead reckoning on the wheels, which resolve a tenth of a
millimetre and a seventh of a degree), not steered on the pose estimate, whose per-frame noise
is larger than the corrections: the settle after the plan measures what they did.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from hbvs.control.endgame.rule import EndgameParams


class Move(StrEnum):
    """What the endgame is doing."""

    SETTLE = "settle"
    TURN = "turn"
    DRIVE = "drive"


@dataclass(frozen=True)
class Segment:
    """A turn in place to ``heading`` (radians), or a straight drive of ``distance`` metres
    along it (negative: backwards).
    """

    kind: Move
    heading: float
    distance: float = 0.0


def reverse_distance(lateral_m: float, params: EndgameParams) -> float:
    """How far behind the target a lateral fix backs up, metres.

    Proportional to the lateral error (room for the look-ahead to remove it), at least
    ``back_min_m``, at most ``back_max_m`` unless the error itself needs more (three times it).
    """
    prop = min(params.back_max_m, params.back_per_lateral * abs(lateral_m))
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


def shift_segments(lateral_m: float, depth_m: float, params: EndgameParams) -> list[Segment]:
    """A shift from ``(x, z)`` (metres): turn, back up, turn back to zero, drive to the depth."""
    heading, length, back = shift_plan(lateral_m, params)
    return [
        Segment(Move.TURN, heading),
        Segment(Move.DRIVE, heading, -length),
        Segment(Move.TURN, 0.0),
        Segment(Move.DRIVE, 0.0, back - depth_m),
    ]


def creep_segments(depth_m: float, turn_first: bool) -> list[Segment]:
    """A creep along the axis to depth zero, after a turn to zero heading if ``turn_first``."""
    drive = [Segment(Move.DRIVE, 0.0, -depth_m)]
    return [Segment(Move.TURN, 0.0), *drive] if turn_first else drive


@dataclass(frozen=True)
class Pacing:
    """How the loop slows the moves down (the homing controller's dead-time schedule).

    Attributes
    ----------
    pace : float
        Fraction of full speed the loop's dead time allows (1: full speed).
    k_phi, w_max : float
        Heading gain (1/s) and turn-rate limit (rad/s) of the turns, already paced.
    period_s : float
        The loop's period, seconds (0: not known yet); timed drives last whole periods.
    lag_frames : int
        Frames a settle skips beyond ``settle_skip``: images older than a period still show
        the robot moving.
    """

    pace: float = 1.0
    k_phi: float = 1.0
    w_max: float = 1.0
    period_s: float = 0.0
    lag_frames: int = 0


def timed_move(
    t: float, amount: float, top: float, gain: float, pacing: Pacing, floor: float
) -> tuple[float, float]:
    """Rate (signed as ``amount``) and end time (s) of a timed move of ``amount`` from ``t``.

    The rate is ``gain`` times the amount (a short move lasts ``1 / gain`` seconds) up to
    ``top``, both slower on a slow loop (``pacing.pace``), never below ``floor`` per second
    (stepper wheels need a step a second to move at all). On a loop of known period a command
    holds for a whole period: the move lasts a whole number of periods, at the rate that covers
    the amount exactly (slower, unless that falls below ``floor``).

    Parameters
    ----------
    t : float
        Start time, seconds.
    amount : float
        Metres of a drive or radians of a turn (negative: backward or clockwise).
    top, gain, floor : float
        Largest rate (per second), rate per unit still to go (1/s) and smallest rate.
    pacing : Pacing
        The loop's pace and period.
    """
    size = abs(amount)
    rate = pacing.pace * min(top, gain * max(size, 1e-4))
    rate = max(rate, floor)
    period = pacing.period_s
    if period <= 0.0:
        return math.copysign(rate, amount), t + size / rate - 1e-6
    periods = max(1, math.ceil(size / (rate * period) - 1e-9))
    if size / (periods * period) < floor:
        periods = max(1, math.floor(size / (floor * period)))
    # less than the floor even over a single period: the floor for that period (a slower rate
    # would make no step at all, and the move would be counted as made)
    rate = max(size / (periods * period), floor)
    return math.copysign(rate, amount), t + (periods - 0.5) * period


def timed_drive(
    t: float, distance_m: float, params: EndgameParams, pacing: Pacing, step_m: float
) -> tuple[float, float]:
    """Speed (m/s, signed as ``distance_m``) and end time (s) of a drive starting at ``t``.

    A short drive goes at ``creep_gain`` times its length (about a second per millimetre), a
    long one at ``speed_m_s``; see :func:`timed_move` (``step_m``: one wheel step, metres).
    """
    return timed_move(t, distance_m, params.speed_m_s, params.creep_gain, pacing, step_m)


def timed_turn(
    t: float, angle_rad: float, params: EndgameParams, pacing: Pacing, step_rad: float
) -> tuple[float, float]:
    """Turn rate (rad/s, signed as ``angle_rad``) and end time (s) of a turn in place from ``t``.

    At ``turn_gain`` times the angle, up to the paced turn-rate limit (``pacing.w_max``); see
    :func:`timed_move` (``step_rad``: the turn of one step of both wheels, radians).
    """
    return timed_move(t, angle_rad, pacing.w_max / pacing.pace, params.turn_gain, pacing, step_rad)
