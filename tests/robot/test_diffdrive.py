"""Differential-drive geometry and the wheel limit."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hbvs.core.errors import ConfigError
from hbvs.robot.diffdrive import DiffDrive


def test_epuck_defaults():
    r = DiffDrive.epuck1()
    assert r.max_wheel_speed == pytest.approx(2 * math.pi * 0.0205, rel=1e-12)  # 1 rev/s
    assert r.max_wheel_speed == pytest.approx(0.129, abs=5e-4)
    assert DiffDrive.epuck2().max_steps_per_s == 1100


def test_turning_left_speeds_up_the_right_wheel():
    r = DiffDrive()
    left, right = r.wheel_speeds(0.0, 1.0)
    assert right > 0 > left
    assert right - left == pytest.approx(r.axle_m)


def test_steps_round_trip():
    r = DiffDrive()
    steps = r.to_steps(0.05, -0.8)
    assert r.from_steps(*steps) == pytest.approx((0.05, -0.8))
    assert r.to_steps(r.max_wheel_speed, 0.0) == pytest.approx((1000.0, 1000.0))


def test_command_within_limits_is_unchanged():
    assert DiffDrive().limit(0.05, 0.5) == (0.05, 0.5)


@pytest.mark.parametrize(("v", "w"), [(0.5, 0.0), (0.1, 3.0), (-0.2, -1.0), (0.0, 20.0)])
def test_limit_keeps_curvature_and_saturates_one_wheel(v, w):
    r = DiffDrive()
    lv, lw = r.limit(v, w)
    left, right = r.wheel_speeds(lv, lw)
    assert max(abs(left), abs(right)) == pytest.approx(r.max_wheel_speed)
    assert lv * w == pytest.approx(lw * v, abs=1e-15)  # same w / v
    assert math.copysign(1, lv) == math.copysign(1, v) or v == 0


def test_non_finite_command_stops():
    assert DiffDrive().limit(math.nan, 0.1) == (0.0, 0.0)


def test_invalid_geometry_is_rejected():
    with pytest.raises(ConfigError, match="axle_m"):
        DiffDrive(axle_m=0.0)


@pytest.mark.parametrize("field", ["wheel_radius_m", "axle_m", "steps_per_rev", "max_steps_per_s"])
@pytest.mark.parametrize("value", [math.inf, math.nan, -1.0, "fast"])
def test_a_geometry_that_is_not_a_positive_finite_number_is_rejected(field, value):
    with pytest.raises(ConfigError, match=field):
        DiffDrive(**{field: value})


def test_a_limit_that_overflows_is_rejected():
    """Each value finite, the wheel limit they make not: no command would ever be limited."""
    with pytest.raises(ConfigError, match="wheel limit"):
        DiffDrive(wheel_radius_m=1e300, steps_per_rev=1, max_steps_per_s=1e300)


@pytest.mark.parametrize(
    ("v", "w"), [(1e308, 1e308), (-1.7e308, 1.7e308), (1e300, 0.0), (0.0, -1e300), (1e200, 5.0)]
)
def test_huge_commands_are_scaled_down_like_any_other(v, w):
    """Their wheel speeds overflow; they still come out at the wheel limit, curvature kept."""
    r = DiffDrive()
    lv, lw = r.limit(v, w)
    assert math.isfinite(lv) and math.isfinite(lw)
    assert max(abs(s) for s in r.wheel_speeds(lv, lw)) == pytest.approx(r.max_wheel_speed)
    s = max(abs(v), abs(w))
    assert abs(lv * (w / s) - lw * (v / s)) <= 1e-9 * max(abs(lv), abs(lw))


@pytest.mark.parametrize(("v", "w"), [("a", 1), (None, 0.0), (math.inf, 0.0), (0.1, [1])])
def test_what_is_not_a_pair_of_numbers_gives_a_stop(v, w):
    assert DiffDrive().limit(v, w) == (0.0, 0.0)


@settings(max_examples=500, deadline=None, derandomize=True, database=None)
@given(
    v=st.floats(allow_nan=True, allow_infinity=True),
    w=st.floats(allow_nan=True, allow_infinity=True),
    max_steps=st.floats(1.0, 1e5),
)
def test_limit_is_safe_for_any_input(v, w, max_steps):
    r = DiffDrive(max_steps_per_s=max_steps)
    lv, lw = r.limit(v, w)
    assert math.isfinite(lv) and math.isfinite(lw)
    assert max(abs(s) for s in r.wheel_speeds(lv, lw)) <= r.max_wheel_speed * (1 + 1e-12)
    if not (math.isfinite(v) and math.isfinite(w)):
        assert (lv, lw) == (0.0, 0.0)
    elif max(abs(s) for s in r.wheel_speeds(v, w)) <= r.max_wheel_speed:
        assert (lv, lw) == (v, w)
    else:  # at the limit, in the same direction in (v, w): the same curvature
        assert max(abs(s) for s in r.wheel_speeds(lv, lw)) == pytest.approx(r.max_wheel_speed)
        s = max(abs(v), abs(w))
        assert abs(lv * (w / s) - lw * (v / s)) <= 1e-9 * max(abs(lv), abs(lw))


def test_the_quickest_homing_by_hand():
    from hbvs.robot.diffdrive import quickest_homing_s

    d = DiffDrive()
    v = d.max_wheel_speed  # 0.1288 m/s
    w = 2 * v / d.axle_m  # 4.86 rad/s in place
    # straight ahead of the target, facing it: drive only
    assert quickest_homing_s(0.0, -0.3, 0.0, d) == pytest.approx(0.3 / v)
    # 0.3 m right of it, facing the wall: turn 90 deg left, drive, turn back 90 deg
    assert quickest_homing_s(0.3, 0.0, 0.0, d) == pytest.approx(0.3 / v + math.pi / w)
    # past the target facing the wall: backing up needs no turn at all
    assert quickest_homing_s(0.0, 0.2, 0.0, d) == pytest.approx(0.2 / v)
    # at the target, turned: a turn in place
    assert quickest_homing_s(0.0, 0.0, 1.0, d) == pytest.approx(1.0 / w)
    # the report's start: 3.3 s (the figure)
    assert quickest_homing_s(0.12, -0.40, math.radians(20), d) == pytest.approx(3.31, abs=0.01)
