"""The pace a run achieves: period, latency, the minimum rate; and a controller that adapts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.config import resolve_config
from hbvs.control.fov_homing import FovHomingController, FovHomingParams
from hbvs.core.geometry import ScaledPose
from hbvs.core.measurement import Measurement
from hbvs.record.runlog import read_log
from hbvs.runtime.pace import WINDOW, Pace
from hbvs.sim.run import simulate


def test_rate_and_latency_are_measured():
    pace = Pace()
    for k in range(11):
        assert pace.step(0.5 * k, 0.4 + 0.01 * (k % 3)) == ""
    s = pace.summary()
    assert s["achieved_rate_hz"] == pytest.approx(2.0)
    assert s["latency_median_s"] == pytest.approx(0.41) and s["latency_p90_s"] >= 0.41


def test_below_the_minimum_rate_it_says_so_once_a_window_is_seen():
    pace = Pace(min_rate_hz=0.5)
    messages = [pace.step(3.0 * k, 0.0) for k in range(WINDOW + 1)]
    assert messages[:-1] == [""] * WINDOW  # a window of periods first
    assert "0.33 Hz, below the minimum 0.5 Hz" in messages[-1] and "min_rate_hz" in messages[-1]
    fast = Pace(min_rate_hz=0.5)
    assert all(fast.step(0.5 * k, 0.0) == "" for k in range(50))


def _m(t, latency):
    pose = ScaledPose(0.2, -0.8, 0.1)
    return Measurement(t=t, valid=True, H=np.eye(3), pose_scaled=pose, latency_s=latency)


def test_the_homing_law_slows_down_as_a_whole_for_the_dead_time():
    p = FovHomingParams(predict=False)  # the same pose in: the same geometry out
    fastest = max(p.k_phi, p.k_v, p.endgame.creep_gain)
    fast, slow = FovHomingController(p, math.radians(60)), FovHomingController(p, math.radians(60))
    for k in range(6):
        a = fast.update(_m(0.1 * k, 0.02))  # 10 Hz, a fraction of a sample old: full speed
        b = slow.update(_m(0.5 * k, 0.4))  # 2 Hz, 0.4 s old images
    assert fast.pace == 1.0
    dead = 0.4 + 0.25
    assert slow.pace == pytest.approx(p.dead_time_gain / (dead * fastest))
    # the same geometry, slower: the command's curvature is kept
    assert b.v == pytest.approx(slow.pace * a.v) and b.w == pytest.approx(slow.pace * a.w)
    # predicting the pose takes most of the latency out of the dead time: a faster pace
    p = FovHomingParams()
    slow = FovHomingController(p, math.radians(60))
    for k in range(6):
        slow.update(_m(0.5 * k, 0.4))
    dead = p.prediction_residual * 0.4 + 0.25
    assert slow.pace == pytest.approx(p.dead_time_gain / (dead * fastest))


@pytest.mark.parametrize("rate", [10.0, 2.0])
def test_a_slow_sampled_loop_homes_without_shaking(tmp_path, rate):
    cfg = resolve_config(
        overrides={"fidelity": "points", "loop": {"rate_hz": rate, "duration_s": 300}}
    )
    s = simulate(cfg, tmp_path, figures=False)
    assert s["stop_reason"] == "converged" and s["reached_target"]
    assert s["achieved_rate_hz"] == pytest.approx(rate)
    assert s["latency_median_s"] == pytest.approx(1.0 / rate)  # one sample of delay
    w = np.array(read_log(tmp_path / "log.csv")["w"], float)[-40:]
    signs = np.sign(w[np.abs(w) > 1e-6])
    assert np.sum(np.diff(signs) != 0) <= 6


def test_a_slow_loop_says_so_when_its_time_runs_out():
    from hbvs.runtime.pace import Pace

    slow = Pace()
    for k in range(10):
        slow.step(0.6 * k, 0.7)  # 1.7 Hz, 0.7 s old images, of 10 Hz configured
    text = slow.slowness(10.0)
    assert "slow loop (1.7 Hz of the 10 configured, images 0.7 s old)" in text
    assert "--duration" in text
    fast = Pace()
    for k in range(10):
        fast.step(0.1 * k, 0.1)
    assert fast.slowness(10.0) == ""
