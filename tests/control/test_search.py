"""Searching for the target: wait, turn towards the last sighting, confirm, home; the budget."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.control.base import Command, Status
from hbvs.control.search import Mode, SearchingController, SearchParams, with_search
from hbvs.core.geometry import ScaledPose
from hbvs.core.measurement import Measurement


class Inner:
    """A homing controller that drives forward on every valid measurement."""

    name = "inner"
    telemetry_fields = ("k",)

    def __init__(self):
        self.resets = 0
        self.seen = []

    def reset(self):
        self.resets += 1

    def update(self, m):
        if not m.valid:
            return Command.stop(Status.HOLD, m.reason)
        self.seen.append(m.t)
        return Command(0.05, 0.0, Status.RUNNING, "", {"k": 1.0})

    def summary_state(self):
        return {"reversals": 0}


def _seen(t, x=0.1, z=-0.8, phi_deg=0.0):
    pose = ScaledPose(x, z, math.radians(phi_deg))
    return Measurement(t=t, valid=True, H=np.eye(3), pose_scaled=pose)


def _lost(t):
    return Measurement.invalid(t, "too few matches")


def _run(c, frames):
    return [c.update(m) for m in frames]


def test_the_first_sighting_is_confirmed_then_measurements_go_to_the_homing_controller():
    inner = Inner()
    c = SearchingController(inner, SearchParams(confirm_frames=3))
    cmds = _run(c, [_seen(0.1 * k) for k in range(4)])
    assert [cmd.v for cmd in cmds] == [0.0, 0.0, 0.05, 0.05]
    assert inner.seen == pytest.approx([0.2, 0.3])
    assert c.mode is Mode.HOMING and cmds[-1].telemetry["search"] == 0.0 and c.searches == 0
    assert c.telemetry_fields == ("k", "search")


def test_a_short_loss_is_waited_out_then_homing_goes_on():
    c = SearchingController(Inner(), SearchParams(wait_s=1.0, confirm_frames=1))
    c.update(_seen(0.0))
    cmds = _run(c, [_lost(0.1 * k) for k in range(1, 9)])  # 0.8 s without the target
    assert all(cmd.status is Status.HOLD and (cmd.v, cmd.w) == (0.0, 0.0) for cmd in cmds)
    assert c.mode is Mode.WAITING and c.searches == 0
    assert c.update(_seen(0.9)).v == 0.05 and c.mode is Mode.HOMING


@pytest.mark.parametrize(("x", "turn"), [(0.3, "left"), (-0.3, "right")])
def test_it_searches_towards_the_last_sighting(x, turn):
    # the target's centre was last seen to the left (x > 0: the robot right of the target,
    # facing ahead), so the robot turns left (w > 0); and the other way round
    c = SearchingController(Inner(), SearchParams(wait_s=0.5, confirm_frames=1))
    c.update(_seen(0.0, x=x, z=-1.0, phi_deg=-25.0 if x > 0 else 25.0))
    cmds = _run(c, [_lost(0.1 * k) for k in range(1, 8)])
    assert c.mode is Mode.SEARCHING and c.searches == 1
    w = cmds[-1].w
    assert cmds[-1].status is Status.RUNNING and cmds[-1].v == 0.0
    assert (w > 0) == (turn == "left") and abs(w) == SearchParams().rate_rad_s


def test_without_a_sighting_it_turns_the_default_way():
    for direction, sign in (("left", 1), ("right", -1)):
        c = SearchingController(
            Inner(), SearchParams(wait_s=0.0, start_wait_s=0.0, default_direction=direction)
        )
        assert np.sign(c.update(_lost(0.0)).w) == sign


def test_found_target_is_confirmed_over_frames_before_homing_resumes():
    inner = Inner()
    c = SearchingController(inner, SearchParams(wait_s=0.0, start_wait_s=0.0, confirm_frames=3))
    _run(c, [_lost(0.1 * k) for k in range(5)])
    cmds = _run(c, [_seen(0.5 + 0.1 * k) for k in range(3)])
    assert [cmd.v for cmd in cmds[:2]] == [0.0, 0.0] and cmds[1].w == 0.0  # standing still
    assert c.mode is Mode.HOMING and cmds[2].v == 0.05
    assert inner.resets == 2  # the run's start, and a fresh start from the confirmed pose


def test_a_spurious_fit_is_never_taken_for_the_target():
    """Another wall's texture may give a valid homography now and then, never a steady pose."""
    inner = Inner()
    c = SearchingController(inner, SearchParams(wait_s=0.0, start_wait_s=0.0, max_turns=1.0))
    rng = np.random.default_rng(3)
    t, status = 0.0, Status.RUNNING
    while status is Status.RUNNING:
        if rng.random() < 0.5:  # a wild pose every other frame
            m = _seen(t, rng.uniform(-2, 2), rng.uniform(-3, 0), rng.uniform(-90, 90))
        else:
            m = _lost(t)
        status = c.update(m).status
        t += 0.1
        assert t < 120
    assert status is Status.LOST and not inner.seen
    assert c.mode is not Mode.HOMING


def test_the_search_budget_ends_the_run_as_lost():
    c = SearchingController(
        Inner(), SearchParams(wait_s=0.0, start_wait_s=0.0, rate_rad_s=0.5, max_turns=1.0)
    )
    t, cmd = 0.0, None
    for _ in range(1000):  # 100 s: far beyond one turn at 0.5 rad/s
        cmd = c.update(_lost(t))
        if cmd.status.terminal:
            break
        t += 0.1
    assert cmd.status is Status.LOST and (cmd.v, cmd.w) == (0.0, 0.0)
    assert t == pytest.approx(2 * math.pi / 0.5, abs=0.15)  # one full turn
    assert "target not found" in cmd.message and "1.00 turn" in cmd.message
    state = c.summary_state()
    assert state["searches"] == 1 and state["search_turns"] == pytest.approx(1.0, abs=0.02)
    # the time budget too
    c = SearchingController(
        Inner(), SearchParams(wait_s=0.0, start_wait_s=0.0, max_time_s=3.0, max_turns=50)
    )
    statuses = [c.update(_lost(0.1 * k)).status for k in range(40)]
    assert Status.LOST in statuses and statuses.index(Status.LOST) == 30


def test_the_seed_law_stays_faithful_unless_asked():
    inner = Inner()
    assert with_search(inner, SearchParams(), is_seed=True) is inner
    assert isinstance(with_search(inner, SearchParams(seed_too=True), True), SearchingController)
    assert with_search(inner, SearchParams(enabled=False), is_seed=False) is inner


def test_at_the_start_it_waits_only_briefly_and_after_a_loss_the_full_wait():
    p = SearchParams(wait_s=1.0, start_wait_s=0.3)
    c = SearchingController(Inner(), p)
    modes = [(c.update(_lost(0.1 * k)), c.mode)[1] for k in range(6)]
    assert modes[:3] == [Mode.WAITING] * 3 and modes[3] is Mode.SEARCHING  # 0.3 s, not 1 s
    c = SearchingController(Inner(), SearchParams(wait_s=1.0, start_wait_s=0.3, confirm_frames=1))
    c.update(_seen(0.0))
    modes = [(c.update(_lost(0.1 + 0.1 * k)), c.mode)[1] for k in range(12)]
    assert modes[:10] == [Mode.WAITING] * 10 and modes[10] is Mode.SEARCHING  # a full second
