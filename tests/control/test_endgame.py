"""The stop rule at the noise limit: tolerances from the estimate's spread and the wheels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.control.endgame import (
    Endgame,
    EndgameParams,
    Move,
    Pacing,
    Resolution,
    Settled,
    Verdict,
    creep_segments,
    reverse_distance,
    shift_plan,
    shift_segments,
    timed_drive,
    tolerances,
    verdict,
)
from hbvs.core.geometry import Pose
from hbvs.core.unicycle import integrate_unicycle

EPUCK = Resolution.of_wheels(2 * math.pi * 0.0205 / 1000, 0.053)


def _settled(mean, std, n=12, seed=0):
    rng = np.random.default_rng(seed)
    return Settled.of([tuple(np.asarray(mean) + rng.normal(0, std, 3)) for _ in range(n)])


def test_settled_mean_and_standard_error_leave_wild_estimates_out():
    s = Settled.of([(1.0, 2.0, 0.0), (3.0, 2.0, 0.0), (2.0, 2.0, 0.0)])
    assert s.mean == (2.0, 2.0, 0.0) and s.frames == 3
    assert s.stderr[0] == pytest.approx(1.0 / math.sqrt(3.0)) and s.stderr[1] == 0.0
    rng = np.random.default_rng(1)
    poses = [tuple(rng.normal(0.0, 1e-3, 3)) for _ in range(400)]
    calm = Settled.of(poses)
    assert calm.stderr[0] == pytest.approx(1e-3 / 20.0, rel=0.1) and calm.frames >= 398
    wild = Settled.of([*poses, (7.0, -9.0, 1.0)])  # a decomposition gone wrong, once
    assert wild.frames == calm.frames and wild.mean == pytest.approx(calm.mean)


def test_tolerance_is_confidence_times_the_standard_error_above_the_floors():
    p = EndgameParams(confidence=3.0, position_floor_m=0.0, heading_floor_deg=0.0)
    s = _settled((0.0, 0.0, 0.0), 1e-3, n=100)
    tol_x, tol_z, tol_phi = tolerances(s, p, Resolution())
    assert tol_x == pytest.approx(3 * s.stderr[0]) and tol_z == pytest.approx(3 * s.stderr[1])
    # a quiet estimate: the wheels' half step is the limit
    quiet = _settled((0.0, 0.0, 0.0), 1e-9)
    tol_x, _, tol_phi = tolerances(quiet, p, EPUCK)
    assert tol_x == pytest.approx(EPUCK.position_m / 2)
    assert math.degrees(tol_phi) == pytest.approx(0.0696, abs=1e-3)  # half a step over the axle


def test_e_puck_resolution():
    assert EPUCK.position_m == pytest.approx(0.1288e-3, rel=1e-3)
    assert math.degrees(EPUCK.heading_rad) == pytest.approx(0.139, abs=1e-3)


@pytest.mark.parametrize(
    ("mean", "std", "expected"),
    [
        ((0.0, 0.0, 0.0), 2e-4, Verdict.DONE),  # noise only
        ((1e-4, -5e-5, 0.0), 2e-4, Verdict.DONE),  # below 3 standard errors
        ((1e-3, 0.0, 0.0), 2e-4, Verdict.LATERAL),  # a real lateral error comes first
        ((1e-3, 2e-3, 0.01), 2e-4, Verdict.LATERAL),
        ((0.0, 1e-3, 0.0), 2e-4, Verdict.CREEP),
        ((0.0, 0.0, math.radians(0.3)), 2e-4, Verdict.CREEP),  # heading off by 2 steps
        ((0.0, 0.0, math.radians(0.05)), 1e-6, Verdict.DONE),  # under half a step: stay
    ],
)
def test_verdict(mean, std, expected):
    assert verdict(_settled(mean, std), EndgameParams(), EPUCK) is expected


def test_a_shift_backs_up_along_the_heading_that_removes_the_lateral_error():
    p = EndgameParams()
    for x in (0.002, -0.0007, 0.006):
        heading, length, back = shift_plan(x, p)
        assert p.shift_min_m <= back <= p.shift_max_back_m
        assert math.copysign(1.0, heading) == -math.copysign(1.0, x)
        moved = integrate_unicycle(Pose(x, 0.0, heading), -0.01, 0.0, length / 0.01)
        assert moved.x == pytest.approx(0.0, abs=1e-12)
        assert moved.z == pytest.approx(-back)


def test_reverse_distance_grows_with_the_error():
    p = EndgameParams(back_max_m=0.12)
    assert reverse_distance(0.0, p) == p.back_min_m
    assert reverse_distance(0.003, p) == pytest.approx(max(p.back_min_m, 0.09))
    assert reverse_distance(0.02, p) == pytest.approx(0.12)  # capped at back_max_m
    assert reverse_distance(0.1, p) == pytest.approx(0.3)  # three times the error


def test_creep_gain_sets_the_speed_and_so_the_duration_of_a_short_drive():
    p = EndgameParams(creep_gain=1.0, speed_m_s=0.015)
    speed, end = timed_drive(0.0, -0.001, p, Pacing(), 0.0)  # 1 mm back, no known period
    assert speed == pytest.approx(-0.001) and end == pytest.approx(1.0, abs=1e-5)
    speed, end = timed_drive(0.0, 0.001, p.model_copy(update={"creep_gain": 0.5}), Pacing(), 0.0)
    assert speed == pytest.approx(0.0005) and end == pytest.approx(2.0, abs=1e-5)
    # a long one goes at speed_m_s; a slow loop slows both
    speed, _ = timed_drive(0.0, 0.05, p, Pacing(pace=0.5), 0.0)
    assert speed == pytest.approx(0.5 * p.speed_m_s)
    # whole periods of a known loop: 10 periods of 0.1 s, ending half a period early
    speed, end = timed_drive(3.0, 0.001, p, Pacing(period_s=0.1), 0.0)
    assert speed == pytest.approx(0.001) and end == pytest.approx(3.95)


def test_a_corrective_turn_is_timed_like_a_drive():
    from hbvs.control.endgame import timed_turn

    p = EndgameParams(turn_gain=5.0)
    # 2 deg at 5/s: 0.2 s, at most the paced turn-rate limit; no known period: exact
    rate, end = timed_turn(0.0, math.radians(2.0), p, Pacing(w_max=3.0), 0.0)
    assert rate == pytest.approx(5.0 * math.radians(2.0)) and end == pytest.approx(0.2, abs=1e-5)
    rate, _ = timed_turn(0.0, -2.0, p, Pacing(w_max=3.0), 0.0)  # a large one: the limit
    assert rate == pytest.approx(-3.0)
    # on a 10 Hz loop: whole periods at the rate that turns exactly the angle
    rate, end = timed_turn(1.0, 0.05, p, Pacing(w_max=3.0, period_s=0.1), 0.0)
    assert rate * 0.2 == pytest.approx(0.05) and end == pytest.approx(1.15)


def test_a_move_below_the_wheels_slowest_rate_goes_at_that_rate_for_a_period():
    """A slow loop (0.7 s) and a turn of a third of a step of both wheels: the exact rate
    would round to no step a second, and the move would be counted as made while the robot
    stood still (a real-time loop at 1.4 Hz spent a minute on such turns)."""
    from hbvs.control.endgame import timed_turn

    floor = 2 * EPUCK.heading_rad  # a step a second of both wheels, opposite ways
    angle = floor / 3
    rate, end = timed_turn(0.0, angle, EndgameParams(), Pacing(period_s=0.7), floor)
    assert rate == pytest.approx(floor) and end == pytest.approx(0.35)
    rate, _ = timed_turn(0.0, -angle, EndgameParams(), Pacing(period_s=0.7), floor)
    assert rate == pytest.approx(-floor)
    # above the floor over one period: the exact rate, as before
    rate, _ = timed_turn(0.0, 2 * floor, EndgameParams(), Pacing(period_s=0.7), floor)
    assert rate * 0.7 == pytest.approx(2 * floor)


def test_on_a_loop_slower_than_a_step_a_second_the_shortest_move_sets_the_floors():
    """At 1.4 Hz the slowest turn in place (a step a second of both wheels, opposite ways) held
    for a period turns 0.19 deg: a residual of 0.083 deg is not worth a turn there, though it is
    on a 10 Hz loop (a real-time loop at 1.4 Hz turned at it for a minute and moved nothing)."""
    from hbvs.control.endgame import on_loop

    assert on_loop(EPUCK, 0.1) == EPUCK and on_loop(EPUCK, 0.5) == EPUCK
    slow = on_loop(EPUCK, 0.7)
    assert math.degrees(slow.heading_rad) == pytest.approx(0.195, abs=1e-3)
    assert slow.position_m == EPUCK.position_m  # a drive's slowest period is under a step
    assert on_loop(EPUCK, 2.0).position_m == pytest.approx(2 * EPUCK.position_m)
    residual = _settled((0.0, 0.0, math.radians(0.083)), 1e-7)
    assert verdict(residual, EndgameParams(), on_loop(EPUCK, 0.1)) is Verdict.CREEP
    assert verdict(residual, EndgameParams(), slow) is Verdict.DONE
    endgame = Endgame(EndgameParams(), EPUCK, (0.005, math.radians(0.2)), 4.0, 3.0)
    endgame.schedule(1.0, 0.7, 0.75)
    assert math.degrees(endgame.tolerances()[2]) == pytest.approx(0.0975, abs=1e-3)


def test_the_plans_of_a_shift_and_a_creep():
    p = EndgameParams()
    turn, back, turn_back, drive_in = shift_segments(0.002, 0.0005, p)
    heading, length, depth = shift_plan(0.002, p)
    assert [s.kind for s in (turn, back, turn_back, drive_in)] == [Move.TURN, Move.DRIVE] * 2
    assert (turn.heading, back.distance, drive_in.distance) == (heading, -length, depth - 0.0005)
    assert [s.kind for s in creep_segments(0.001, turn_first=True)] == [Move.TURN, Move.DRIVE]
    assert creep_segments(0.001, turn_first=False)[0].distance == -0.001


def test_schedule_paces_the_turns_and_counts_the_frames_older_than_a_period():
    eg = Endgame(EndgameParams(), EPUCK, (0.005, math.radians(0.2)), 2.0, 1.0)
    assert eg.pacing == Pacing(1.0, 2.0, 1.0, 0.0, 0)
    eg.schedule(0.5, 0.1, 0.25)
    assert eg.pacing == Pacing(0.5, 1.0, 0.5, 0.1, 2)
    eg.start(moving=True)
    assert eg._skip == EndgameParams().settle_skip + 2
